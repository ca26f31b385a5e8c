"""Every true/false parameter of every controller (its model and solver tables too)
rejects anything else with an error naming the field."""

import dataclasses

import pytest

from cmommt.controllers import make_controller
from cmommt.controllers.base import available_controllers, get_controller
from cmommt.errors import ConfigError


def _bool_keys(params_cls, prefix=""):
    defaults = params_cls()
    for f in dataclasses.fields(params_cls):
        value = getattr(defaults, f.name)
        if f.type in ("bool", bool):
            yield prefix + f.name
        elif dataclasses.is_dataclass(value):
            yield from _bool_keys(type(value), prefix + f.name + ".")


CASES = [(name, key) for name in available_controllers()
         for key in _bool_keys(get_controller(name).Params)]


def test_the_controllers_have_flags_to_check():
    assert {"lp_first", "warm_start", "seek_held", "formulation.fixed_targets"} <= {k for _, k in CASES}


@pytest.mark.parametrize(("name", "key"), CASES)
@pytest.mark.parametrize("bad", ["maybe", 1, None])
def test_a_flag_takes_only_true_or_false(name, key, bad):
    with pytest.raises(ConfigError) as err:
        make_controller(name, {key: bad})
    assert err.value.field == f"controller.{key}"
    assert "must be true or false" in err.value.message
