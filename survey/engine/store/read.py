"""Reading a store that may be damaged: what breaks while a command reads it
(truncated or missing metadata, a missing array or attribute, a chunk that fails
its checksum) becomes `UnreadableStore`, whose message names the store and,
where it can be known, the damaged file, array or key. Never a traceback.

Only the reading is wrapped here; what is damaged, block by block, is
`survey verify`'s to find (survey/engine/verify.py).
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import zarr

from survey.errors import SurveyError, UnreadableStore

from .store import damaged_metadata

__all__ = ["REQUIRED_ATTRS", "check_metadata", "reading", "require_attrs"]

# Root attrs every gear-survey store has and the commands read (survey/engine/store.py).
REQUIRED_ATTRS = ("spec_name", "spec_hash", "spec_text", "method", "n_points", "n_blocks")


def _advice(paths) -> str:
    return f"expected an intact store (`survey verify {paths[0]}` lists the damage)"


@contextlib.contextmanager
def reading(*stores):
    """Turn the errors of reading `stores` (paths) into UnreadableStore naming them; an
    error of the package itself (a partial or damaged store, bad input) passes unchanged."""
    paths = [str(s) for s in stores]
    named = " or ".join(repr(p) for p in paths)
    try:
        yield
    except SurveyError:
        raise
    except json.JSONDecodeError:
        damaged = [f for p in paths if Path(p).is_dir() for f in _damaged_files(p)]
        where = ", ".join(repr(d) for d in damaged) or "a metadata file"
        raise UnreadableStore(
            f"STORE {named} cannot be read: {where} does not parse: {_advice(paths)}"
        ) from None
    except KeyError as err:
        raise UnreadableStore(
            f"STORE {named} cannot be read: {err.args[0]!r} is missing: {_advice(paths)}"
        ) from None
    except (zarr.errors.BaseZarrError, OSError) as err:
        raise UnreadableStore(f"STORE {named} cannot be read: {err}: {_advice(paths)}") from None
    except ValueError as err:
        if "checksum" not in str(err):  # zarr's CRC-32C codec: "... checksum do not match"
            raise
        raise UnreadableStore(
            f"STORE {named} cannot be read: a chunk fails its checksum (damaged data): "
            f"{_advice(paths)}"
        ) from None


def _damaged_files(store) -> list[str]:
    return [f"{store}/{name + '/' if name else ''}zarr.json" for name in damaged_metadata(store)]


def check_metadata(store) -> None:
    """UnreadableStore naming every metadata file of `store` that does not parse.

    Checked before zarr reads the store: zarr reads the metadata concurrently, and one
    document that fails leaves the others' reads pending, which Python reports at exit.
    """
    damaged = _damaged_files(store)
    if damaged:
        raise UnreadableStore(
            f"STORE {str(store)!r} cannot be read: {', '.join(repr(d) for d in damaged)} "
            f"does not parse: {_advice([store])}"
        )


def require_attrs(store, attrs) -> None:
    """UnreadableStore naming the first root attr of REQUIRED_ATTRS that `attrs` lacks."""
    missing = [key for key in REQUIRED_ATTRS if key not in attrs]
    if missing:
        raise UnreadableStore(
            f"STORE {str(store)!r} cannot be read: its root attrs lack {missing[0]!r}: "
            "expected a store written by `survey run`"
        )
