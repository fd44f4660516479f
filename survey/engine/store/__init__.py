"""The survey store, one interface as xarray's backends are: `format` (what every
store holds and how it is named), `write` (create, write a block, finish), `read`
(`open_store` and the guarded reads), `verify` (find and repair damage) and `reuse`
(copy the done points of an earlier store). Nothing is imported here, so that the
format's names can be read without the writer's dependencies."""
