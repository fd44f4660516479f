"""Write one benchmark's section of benchmarks/RESULTS.md, with date and machine.

A section is the generated part (stamp, what was measured, the tables) and, below
the KEPT marker, a hand-written reading of the numbers that a re-run keeps.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import re
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).with_name("RESULTS.md")
KEPT = "<!-- written by hand below: a re-run of the benchmark keeps it -->"


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table: `header` names the columns (units in brackets), `rows` the cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def write_section(title: str, body: str) -> None:
    """Replace (or add) the section '## title' of RESULTS.md.

    The generated part becomes `body`; whatever the section holds below the KEPT
    marker (the hand-written reading) is kept as it is.
    """
    text = RESULTS.read_text() if RESULTS.exists() else "# Benchmark results\n"
    stamp = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    pattern = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
    old = pattern.search(text)
    kept = ""
    if old and KEPT in old.group(0):
        kept = old.group(0).split(KEPT, 1)[1].strip()
    section = f"## {title}\n\n_Run {stamp} on {machine()}._\n\n{body.strip()}\n\n{KEPT}\n\n"
    if kept:
        section += f"{kept}\n\n"
    text = (
        pattern.sub(lambda _: section, text, count=1)
        if old
        else (text.rstrip() + "\n\n" + section)
    )
    RESULTS.write_text(text)
    print(section)
