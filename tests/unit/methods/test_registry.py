"""The method registry is data, kept honest: sorted, importable, settings round-trip."""

import dataclasses

import pytest

from mmbench.methods.base import Method
from mmbench.methods.errors import MethodConfigError
from mmbench.methods.registry import METHODS, availability, make_settings, method_class


def test_registry_is_sorted_and_named_consistently():
    assert list(METHODS) == sorted(METHODS)
    for name, entry in METHODS.items():
        assert entry.name == name and entry.description


@pytest.mark.parametrize("name", sorted(n for n, e in METHODS.items() if e.extra is None))
def test_every_core_method_is_available(name):
    # an optional peer (extra) may be missing; a core method failing to import is a bug
    assert availability()[name] is None, availability()[name]


@pytest.mark.parametrize("name", sorted(METHODS))
def test_settings_have_defaults_presets_apply_and_unknown_keys_fail(name):
    if availability()[name] is not None:
        pytest.skip(availability()[name])
    cls = method_class(name)
    assert issubclass(cls, Method)
    settings = make_settings(name)
    for key, value in METHODS[name].preset.items():
        assert getattr(settings, key) == value
    for f in dataclasses.fields(settings):
        assert isinstance(getattr(settings, f.name), bool | int | float | str)
    with pytest.raises(MethodConfigError, match="valid: "):
        make_settings(name, {"no_such_setting": "1"})
