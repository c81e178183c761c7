import importlib

import smm_pin


def test_all_is_sorted_and_resolves():
    assert smm_pin.__all__ == sorted(smm_pin.__all__)
    for name in smm_pin.__all__:
        assert getattr(smm_pin, name) is not None


def test_submodule_all_resolves():
    for mod in ("angles", "dh", "exceptions", "manifold", "newton", "robot", "tasks"):
        m = importlib.import_module(f"smm_pin.{mod}")
        assert m.__all__ == sorted(m.__all__), mod
        for name in m.__all__:
            assert hasattr(m, name), (mod, name)


def test_version_matches_metadata():
    from importlib.metadata import version

    assert version("smm_pin") == smm_pin.__version__
