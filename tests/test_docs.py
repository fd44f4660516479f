"""The repository carries its own contract: generated pages are current, every
Python block of README.md and docs/*.md runs (in order, against the stores the same
page tells the reader to make), and no file refers to a document outside it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import matplotlib
import pytest

from survey.cli import main
from survey.engine.outputs_reference import outputs_markdown

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
_RUN = re.compile(r"survey run (pipelines/\S+\.toml)")
# What a reader types on a store the page told them to make: report, plot, compare.
_READ = re.compile(r"^survey ((?:report|plot|compare) store/[^#\n]*)", re.M)


def test_outputs_page_is_current():
    page = (REPO / "docs" / "outputs.md").read_text()
    assert page == outputs_markdown(), (
        "run `python -m survey.engine.outputs_reference > docs/outputs.md`"
    )


def _steps(page: Path) -> list[tuple[str, str]]:
    """("run", spec) for each `survey run pipelines/...` of a shell block, ("read",
    arguments) for each `survey report|plot|compare store/...` and ("python", code)
    for each Python block, in page order, up to the last Python block or read."""
    steps = []
    for language, body in _FENCE.findall(page.read_text()):
        if language == "python":
            steps.append(("python", body))
        elif language in ("bash", "sh", "console", ""):
            found = [(m.start(), "run", m.group(1)) for m in _RUN.finditer(body)]
            found += [(m.start(), "read", m.group(1).strip()) for m in _READ.finditer(body)]
            steps += [(kind, content) for _, kind, content in sorted(found)]
    while steps and steps[-1][0] == "run":
        steps.pop()
    return steps


@pytest.mark.parametrize("page", [p for p in PAGES if _steps(p)], ids=lambda p: p.name)
def test_python_blocks_run(page, tmp_path, monkeypatch):
    matplotlib.use("Agg")
    (tmp_path / "pipelines").symlink_to(REPO / "pipelines")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for kind, content in _steps(page):
        if kind == "run":  # in this process: the same results as any scheduler
            assert main(["run", content, "--scheduler", "synchronous", "--no-progress"]) == 0
        elif kind == "read":  # a store the page never told the reader to make: exit 2
            assert main(content.split()) == 0, f"{page.name}: survey {content}"
        else:
            exec(compile(content, f"{page.name} block", "exec"), namespace)


def test_readme_starts_in_a_virtual_environment():
    """The first command of a fresh clone makes and activates a virtual environment,
    before anything is installed."""
    shell = [b for language, b in _FENCE.findall((REPO / "README.md").read_text()) if language]
    first = next(i for i, body in enumerate(shell) if "pip install" in body)
    before = "\n".join(shell[: first + 1])
    assert "python -m venv .venv" in before and ". .venv/bin/activate" in before
    assert before.index(".venv/bin/activate") < before.index("pip install")


# a test module or test data named by its path (the tests mirror the package: a moved
# test takes its references with it)
TEST_FILE = r"(?<![\w/.])tests/[\w/.-]+\.(?:py|toml|json|csv)"


def test_no_file_refers_to_a_document_outside_the_repository():
    # The patterns are split so that this file does not match them itself.
    outside = re.compile(
        "|".join(
            [
                r"\.\./" + "shared",
                "SPEC" + r"\.md",
                "SPEC " + "section",
                "DEVELOP" + "ERS",
                r"(?i:\bissue" + r"s? #?\d+)",
            ]
        )
    )
    files = subprocess.run(
        ["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    found = []
    for name in files:
        path = REPO / name
        if path.suffix in (".png", ".zarr") or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            if outside.search(line):
                found.append(f"{name}:{number}: {line.strip()}")
            for page in re.findall(r"docs/[\w-]+\.md", line) + re.findall(TEST_FILE, line):
                if not (REPO / page).is_file():
                    found.append(f"{name}:{number}: {page} does not exist")
    assert not found, "\n".join(found)
