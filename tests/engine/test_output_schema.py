"""The output schema: each stored output declared once, the methods and the duty-cycle
rules read from it, and the parameter flags that say which axes a method vectorises."""

from collections import Counter

from survey.engine import outputs
from survey.engine.methods import METHODS
from survey.gears.schema import PARAMETERS
from survey.spec.duty import COMBINE


def test_each_stored_output_is_declared_exactly_once():
    # one declaration per store name over the whole table, whichever methods share it
    names = Counter(out.name for d in outputs._TABLE for out in d.expand(d.methods[0]))
    assert [n for n, count in names.items() if count > 1] == []
    for name, method in METHODS.items():
        stored = [o.name for o in method.outputs + method.history_outputs]
        assert len(stored) == len(set(stored)), name
        assert set(stored) <= set(names), name


def test_a_name_shared_by_methods_has_one_unit_and_display_unit():
    for d in outputs._TABLE:
        seen = {(o.units, o.display_unit) for m in d.methods for o in d.expand(m)}
        assert len(seen) == 1, d.name


def test_duty_rules_are_the_schemas():
    declared = {o.name for o in METHODS["timedomain"].outputs if o.duty}
    assert set(COMBINE) == declared
    assert set(COMBINE.values()) <= {"rms", "max", "mean"}


def test_per_mesh_declarations_expand_to_both_meshes():
    names = {o.name for o in METHODS["timedomain"].outputs}
    for stem in ("mesh_force_peak", "dynamic_factor", "dte_orders"):
        assert {f"sun_{stem}", f"ring_{stem}"} <= names


def test_vectorised_axes_and_settings_come_from_the_parameter_flags():
    for name, method in METHODS.items():
        assert method.vector_axes == {n for n, p in PARAMETERS.items() if name in p.vectorised}
    settings = {n for n, p in PARAMETERS.items() if not p.sweepable}
    assert settings <= set(METHODS["timedomain"].parameters)
    assert all(PARAMETERS[n].role == "method" for n in settings)
