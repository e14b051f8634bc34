"""Shared fixtures: the repository's specs and the `brooks` command line, for comparisons with Rust.

The tests that compare with the command line need the `brooks` binary: `BROOKS_BIN`, else the
newest of the workspace's `target/{debug,release}/brooks` (built by `cargo test --workspace` or
`cargo build -p brooks-cli`). Without one they skip, unless `BROOKS_PYTHON_TESTS=required` (CI),
where they fail.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SPECS = REPO / "specs" / "experiments"
BOX_MAZE = str(SPECS / "box-maze.toml")


def _binary() -> Path | None:
    explicit = os.environ.get("BROOKS_BIN")
    if explicit:
        return Path(explicit)
    built = [REPO / "target" / profile / "brooks" for profile in ("debug", "release")]
    built = [p for p in built if p.is_file()]
    return max(built, key=lambda p: p.stat().st_mtime) if built else None


class Cli:
    """The `brooks` command line."""

    def __init__(self, path: Path):
        self.path = path

    def run(self, *args: str) -> str:
        done = subprocess.run([str(self.path), *args], cwd=REPO, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise AssertionError(f"brooks {' '.join(args)} failed:\n{done.stderr}")
        return done.stdout

    def run_json(self, *args: str) -> dict:
        return json.loads(self.run(*args, "--json").strip().splitlines()[-1])


@pytest.fixture(scope="session")
def brooks_cli() -> Cli:
    path = _binary()
    if path is None or not path.is_file():
        message = "no `brooks` binary (set BROOKS_BIN, or run `cargo build -p brooks-cli`)"
        if os.environ.get("BROOKS_PYTHON_TESTS") == "required":
            pytest.fail(message)
        pytest.skip(message)
    return Cli(path)


def read_trace(path: Path) -> list[dict]:
    """The episodes of a JSON Lines trace: header, reset, steps, end."""
    episodes = []
    for line in path.read_text().splitlines():
        record = json.loads(line)
        kind = record["type"]
        if kind == "episode":
            episodes.append({"header": record, "steps": []})
        elif kind == "reset":
            episodes[-1]["reset"] = record
        elif kind == "step":
            episodes[-1]["steps"].append(record)
        elif kind == "end":
            episodes[-1]["end"] = record
    return episodes
