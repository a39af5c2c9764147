"""The installed package: version, exports, typing marker."""

import importlib.metadata
import importlib.resources

import ibsr


def test_version_is_the_distribution_version():
    assert ibsr.__version__ == importlib.metadata.version("ibsr")
    assert ibsr.__version__.count(".") == 2


def test_every_exported_name_exists():
    assert len(ibsr.__all__) == len(set(ibsr.__all__))
    for name in ibsr.__all__:
        assert hasattr(ibsr, name), name


def test_package_is_typed():
    files = importlib.resources.files("ibsr")
    assert files.joinpath("py.typed").is_file()
    assert files.joinpath("_core.pyi").is_file()
