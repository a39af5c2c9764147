import ibsr


def test_version_is_the_crate_version():
    assert ibsr.__version__ == "0.1.0"
