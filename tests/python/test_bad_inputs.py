"""The bad-USD corpus, `tests/fixtures/bad/usd/` (its README.md is the table of cases),
through the real CLI and the real usd-core bridge: every malformed stage is refused with
exit 2 in one `error:` line that names the file and the problem, or (a missing layer, a
cycle) read with a `warning:`; never a traceback, never an output for a refused file,
never a changed input. Then the whole folder through one `batch`, whose records must say
the same.

The corpus found these bridge defects, each pinned by its rows: a string `points`, a
`float[] faceVertexCounts` or a string `radius` (values usd-core returns as authored)
and an xformOp of the wrong type exited 1 with an internal error; so did bytes that are
not UTF-8 in a usda (usd-core's parse error quotes them), a Sphere of radius 0 and a
PointInstancer prototype scaled to 0 (its transform was inverted); a negative
protoIndices entry was reported as the largest entry; a label holding a control
character was refused by the engine in a message naming its temporary leaves file, not
the stage; under `--strict` a warning of several lines (a reference cycle) reached the
user as its first line only.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import PY_SRC, REPO

BIN = REPO / "target" / "release" / "scenegrammar"
CORPUS = REPO / "tests" / "fixtures" / "bad" / "usd"
GRAMMAR = "grammars/bedroom.json"

pytestmark = pytest.mark.skipif(
    not BIN.is_file(), reason=f"{BIN.relative_to(REPO)} is missing: run `cargo build --release` first"
)


@dataclass(frozen=True)
class Row:
    """One row of the corpus table."""

    file: str
    args: tuple[str, ...]
    defect: str
    exit: int
    fragment: str

    @property
    def id(self) -> str:
        return "-".join([Path(self.file).stem.removeprefix("usd_"), *(a.lstrip("-") for a in self.args)])


def read_table() -> list[Row]:
    """The rows of README.md: `| `file` | `args` or — | defect | exit | `fragment` |`."""
    rows = []
    for line in (CORPUS / "README.md").read_text().splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        assert len(cells) == 5, f"a row has 5 cells: {line}"
        file, args, defect, code, fragment = cells
        rows.append(Row(file.strip("`"), tuple(args.strip("`").split()) if args != "—" else (), defect,
                        int(code), fragment.removeprefix("`").removesuffix("`")))
    return rows


ROWS = read_table()


def env() -> dict[str, str]:
    return dict(os.environ, SCENEGRAMMAR_PYTHON=sys.executable,
                PYTHONPATH=os.pathsep.join([str(PY_SRC), os.environ.get("PYTHONPATH", "")]))


def sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def hashes(d: Path) -> dict[str, str]:
    return {str(p.relative_to(d)): sha256(p) for p in sorted(d.rglob("*")) if p.is_file()}


@dataclass
class Run:
    process: subprocess.CompletedProcess
    left_behind: list[str]  # files in the output folder afterwards
    input_before: str
    input_after: str


def parse(row: Row, out_dir: Path) -> Run:
    rel = CORPUS.relative_to(REPO) / row.file
    out_dir.mkdir()
    before = sha256(REPO / rel)
    p = subprocess.run([str(BIN), *row.args, "parse", str(rel), "--grammar", GRAMMAR, "-o", str(out_dir / "out.json")],
                       capture_output=True, text=True, env=env(), cwd=REPO)
    return Run(p, sorted(f.name for f in out_dir.iterdir()), before, sha256(REPO / rel))


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Run]:
    """Every row, parsed two at a time (the test machine has 2 cores), the corpus folder
    hashed before and after all of them."""
    tmp = tmp_path_factory.mktemp("parse")
    folder_before = hashes(CORPUS)
    with ThreadPoolExecutor(max_workers=2) as pool:
        done = dict(zip((r.id for r in ROWS), pool.map(lambda r: parse(r, tmp / r.id), ROWS)))
    assert hashes(CORPUS) == folder_before, "no run adds, changes or removes a file beside its input"
    return done


def test_the_table_and_the_folder_list_the_same_files():
    listed = sorted({r.file for r in ROWS})
    on_disk = sorted(p.name for p in CORPUS.iterdir() if p.name != "README.md")
    assert listed == on_disk, "every file in tests/fixtures/bad/usd/ has a row in README.md, and no row lacks its file"
    assert len(ROWS) == len({r.id for r in ROWS}), "a file appears once per set of args"
    assert all(r.exit in (0, 2) for r in ROWS) and all(r.fragment for r in ROWS)
    assert len(on_disk) >= 25


def test_every_file_is_small():
    for p in CORPUS.iterdir():
        if p.name == "README.md":
            continue
        limit = 1_000 if p.suffix in (".usdc", ".usdz") else 8_000
        assert p.stat().st_size <= limit, f"{p.name} is {p.stat().st_size} bytes; a defect fixture shows one defect at a glance"


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.id)
def test_parse_refuses_a_bad_stage_in_one_line_or_warns(row, runs):
    run = runs[row.id]
    p, rel = run.process, f"tests/fixtures/bad/usd/{row.file}"
    assert p.returncode == row.exit, f"exit {p.returncode}, not {row.exit}\n{p.stderr}"
    assert "Traceback" not in p.stderr and "panicked" not in p.stderr, p.stderr
    errors = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    if row.exit == 2:
        assert len(errors) == 1, f"one error line:\n{p.stderr}"
        assert errors[0].startswith(f"error: {rel}: "), f"the message names the file:\n{errors[0]}"
        assert row.fragment in errors[0], f"{row.fragment!r} not in\n{errors[0]}"
        assert run.left_behind == [], f"no output, whole, partial or temporary: {run.left_behind}"
    else:
        assert errors == [], p.stderr
        warnings = [line for line in p.stderr.splitlines() if line.startswith(f"warning: {rel}: ")]
        assert any(row.fragment in w for w in warnings), f"{row.fragment!r} in no warning:\n{p.stderr}"
        assert run.left_behind == ["out.json"]
    assert run.input_after == run.input_before, "the input is byte-identical afterwards"


def test_batch_over_the_whole_corpus_fails_each_bad_file_alone(tmp_path):
    import jsonschema

    shutil.copytree(CORPUS, tmp_path / "in")
    (tmp_path / "in" / "README.md").unlink()
    before = hashes(tmp_path / "in")
    p = subprocess.run([str(BIN), "batch", "in", "--out", "out", "--grammar", "bedroom", "--quiet", "--jobs", "2"],
                       capture_output=True, text=True, env=env(), cwd=tmp_path)
    assert p.returncode == 1, f"exit {p.returncode}: some files failed\n{p.stderr}"
    assert "Traceback" not in p.stderr and "panicked" not in p.stderr, p.stderr
    assert hashes(tmp_path / "in") == before, "every input is byte-identical afterwards"

    schema = json.loads((REPO / "schemas" / "batch-report.schema.json").read_text())
    validator = jsonschema.Draft202012Validator(schema)
    records = [json.loads(line) for line in (tmp_path / "out" / "batch-report.jsonl").read_text().splitlines()]
    for r in records:
        validator.validate(r)
    files = {Path(r["input"]).name: r for r in records if r["record"] == "file"}
    rows = [r for r in ROWS if not r.args]
    assert sorted(files) == sorted(r.file for r in rows), "one record per file"
    for row in rows:
        record = files[row.file]
        if row.exit == 2:
            assert record["status"] == "failed", (row.file, record)
            assert record["error"].startswith(f"in/{row.file}: ") and row.fragment in record["error"], (row.file, record["error"])
        else:
            assert record["status"] == "done" and record["error"] is None, (row.file, record)
            assert any(row.fragment in w for w in record["warnings"]), (row.file, record["warnings"])
    [summary] = [r for r in records if r["record"] == "summary"]
    assert (summary["total"], summary["done"], summary["failed"]) == (
        len(rows), sum(r.exit == 0 for r in rows), sum(r.exit == 2 for r in rows))
    outputs = sorted(str(f.relative_to(tmp_path / "out")) for f in (tmp_path / "out").rglob("*") if f.is_file())
    assert outputs == sorted(["batch-report.jsonl", *(r.file for r in rows if r.exit == 0)]), \
        "an output for each file done, none for a file failed"


def test_a_prototype_scaled_to_zero_is_read_not_a_crash(tmp_path):
    """Regression: the prototype's transform was inverted to place its meshes, and a zero
    scale (valid USD) exited 1 with `LinAlgError: Singular matrix`."""
    triangle = (CORPUS / "usd_instancer_proto_index_out_of_range.usda").read_text()
    stage = triangle.replace("protoIndices = [0, 1]", "protoIndices = [0, 0]")
    stage = stage.replace('            def Mesh "tri"\n            {\n',
                          '            def Mesh "tri"\n            {\n'
                          '                double3 xformOp:scale = (0, 0, 0)\n'
                          '                uniform token[] xformOpOrder = ["xformOp:scale"]\n')
    assert stage.count("xformOp:scale") == 2 and "[0, 0]" in stage
    (tmp_path / "flat.usda").write_text(stage)
    p = subprocess.run([str(BIN), "parse", "flat.usda", "--grammar", str(REPO / GRAMMAR), "-o", "h.json"],
                       capture_output=True, text=True, env=env(), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    h = json.loads((tmp_path / "h.json").read_text())
    assert h["stats"]["leaves"] == 2, h["stats"]
