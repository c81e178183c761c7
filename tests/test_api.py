import importlib

import smm_pin


def test_all_is_sorted_and_resolves():
    assert smm_pin.__all__ == sorted(smm_pin.__all__)
    for name in smm_pin.__all__:
        assert getattr(smm_pin, name) is not None


def test_every_module_all_is_sorted_and_resolves():
    import pkgutil

    seen = 0
    for info in pkgutil.walk_packages(smm_pin.__path__, "smm_pin."):
        if info.name.endswith("__main__"):
            continue
        m = importlib.import_module(info.name)
        names = getattr(m, "__all__", None)
        if names is None:
            continue
        seen += 1
        assert list(names) == sorted(names), info.name
        for name in names:
            assert hasattr(m, name), (info.name, name)
    assert seen >= 30


def test_version_matches_metadata():
    from importlib.metadata import version

    assert version("smm_pin") == smm_pin.__version__
