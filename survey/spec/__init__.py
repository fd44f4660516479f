"""The survey spec (docs/spec.md), one module per job:

- `model`: `Spec`, a checked spec with every value in SI, its hash, and the entry
  points `load_spec`, `parse_spec`, `load_suite`, `Spec.from_dict` / `from_toml`;
- `parser`: the checks of every key, returning a Spec's fields (it never builds one);
- `design`, `duty`, `sampling`, `optimise`: the [design], [duty_cycle], [sample] and
  optimise tables.

The spec's errors are `survey.errors.SpecError`. This file imports nothing: the engine's
methods read the duty and sampling tables, and the parser reads the methods' table of
parameters, so importing the parser here would close that loop; import each module by
its path.
"""
