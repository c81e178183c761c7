import pytest

from smm_pin import InvalidParameter
from smm_pin.components.unseen import completeness_summary, good_turing_unseen


def test_good_turing_counts_singletons():
    # two components seen once among 10 samples: U = 2/10
    assert good_turing_unseen([1, 1, 8]) == pytest.approx(0.2)
    assert good_turing_unseen([4, 6]) == 0.0
    # failed samples do not count toward n_samples when not given
    assert good_turing_unseen([1, 3], n_samples=8) == pytest.approx(1 / 8)


def test_edge_cases():
    assert good_turing_unseen([]) == 0.0
    assert good_turing_unseen([0, 0]) == 1.0
    with pytest.raises(InvalidParameter):
        good_turing_unseen([-1, 2])
    with pytest.raises(InvalidParameter):
        good_turing_unseen([3, 2], n_samples=4)


def test_summary_complete_only_under_bound():
    s = completeness_summary([1, 99], bound=0.02)
    assert s["unseen_mass"] == pytest.approx(0.01) and s["complete"] is True
    s = completeness_summary([1, 49], bound=0.01)
    assert s["unseen_mass"] == pytest.approx(0.02) and s["complete"] is False
    assert s["component_hits"] == [1, 49] and s["samples"] == 50
    with pytest.raises(InvalidParameter):
        completeness_summary([3], bound=0.0)
