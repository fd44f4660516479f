"""The dependency versions a store records (attr `dependency_versions`) are those
`importlib.metadata.version` gives, read faster from each metadata file's header."""

import importlib.metadata

from survey.engine.store.write import _dependencies, _version, _versions


def _installed(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return ""


def test_every_dependency_as_importlib_metadata_gives_it():
    names = _dependencies()
    assert {"numpy", "xarray", "zarr"} <= set(names)
    assert {n: _version(n) for n in names} == {n: _installed(n) for n in names}
    assert all(_versions()[n] for n in ("numpy", "xarray", "zarr"))  # installed here


def test_a_distribution_not_installed_has_no_version():
    assert _version("gear-survey-no-such-distribution") == ""
