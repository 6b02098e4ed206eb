"""Sweep folders on --resume: checksummed chunk files, damaged folders, enormous grids.

Each test states what it pins. The behaviours are documented in docs/sweeps.md ("Integrity").
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pytest

from l1track.cli import main
from l1track.experiments.sweep import FORMAT, rows_digest, run_chunk, run_sweep
from l1track.experiments.sweep_spec import SweepChunk, sweep_from_dict
from l1track.io.config import config_from_dict
from l1track.validation import ConfigError

# 4 short hover flights (2 s, RMSE from 0.5 s) in chunks of 2
DATA = {
    "sweep": {"chunk_size": 2},
    "base": {"flight": {"duration_s": 2.0, "settle_s": 0.5}, "trajectory": {"type": "hover"}},
    "grid": {"controller": {"kind": ["baseline", "adaptive"]}, "flight": {"seed": [0, 1]}},
}


def _spec():
    return sweep_from_dict(DATA, build_config=config_from_dict)


def _files(out: Path) -> tuple[bytes, bytes]:
    return (out / "results.csv").read_bytes(), (out / "summary.json").read_bytes()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    run_sweep(_spec(), out)
    return out


@pytest.fixture
def done(reference, tmp_path):
    """A copy of the finished reference sweep folder."""
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    return out


def _counting():
    ran: list[int] = []

    def runner(chunk: SweepChunk):
        ran.append(chunk.index)
        return run_chunk(chunk)

    return ran, runner


def test_chunk_files_carry_checksum_and_spec_hash(reference):
    """Every chunk file names the spec hash and carries the SHA-256 of its rows."""
    spec = _spec()
    for p in sorted((reference / "chunks").glob("chunk-*.json")):
        d = json.loads(p.read_text())
        assert d["format"] == FORMAT
        assert d["spec_hash"] == spec.spec_hash
        assert d["rows_sha256"] == rows_digest(d["rows"])


def test_editing_one_number_in_a_chunk_reruns_that_chunk(reference, done):
    """A chunk whose numbers were edited fails verification: resume reruns it (and only it),
    says how many, and the table is the uninterrupted one again."""
    p = done / "chunks" / "chunk-000001.json"
    d = json.loads(p.read_text())
    d["rows"][0]["rmse_m"] = 0.123456  # one number, checksum left as it was
    p.write_text(json.dumps(d) + "\n")
    ran, runner = _counting()
    res = run_sweep(_spec(), done, resume=True, runner=runner)
    assert ran == [1]
    assert res.chunks_rejected == 1
    assert any(
        "1 chunk file(s) failed verification (1 checksum mismatch)" in w for w in res.warnings
    )
    assert _files(done) == _files(reference)


@pytest.mark.parametrize(
    "damage",
    [
        lambda d: d["rows"][1].pop("status"),  # a row missing a key
        lambda d: d.__setitem__("rows", {"a": 1}),  # rows of the wrong type
        lambda d: d.pop("rows_sha256"),  # a file of the old format, no checksum
        lambda d: d.__setitem__("chunk", "x"),
    ],
    ids=["row-missing-key", "rows-not-a-list", "no-checksum", "bad-chunk-index"],
)
def test_damaged_chunk_records_are_rerun_not_tracebacks(reference, done, damage):
    """A chunk file of the wrong shape is rerun, whatever is wrong with it."""
    p = done / "chunks" / "chunk-000000.json"
    d = json.loads(p.read_text())
    damage(d)
    p.write_text(json.dumps(d))
    ran, runner = _counting()
    res = run_sweep(_spec(), done, resume=True, runner=runner)
    assert ran == [0] and res.chunks_rejected == 1
    assert _files(done) == _files(reference)


@pytest.mark.parametrize(
    ("manifest", "field"),
    [
        ([1, 2], "manifest.json = 'list'"),
        ("null", "manifest.json = 'NoneType'"),
        ({"chunk_size": "x"}, "chunk_size = 'x'"),
        ({"chunk_size": 0}, "chunk_size = 0"),
        ({"n_chunks": 7}, "n_chunks = 7"),
        ({"spec_hash": None}, "spec_hash = None"),
        ({"format": "other/9"}, "format = 'other/9'"),
    ],
)
def test_manifest_of_the_wrong_shape_is_a_clear_error(done, manifest, field):
    """A manifest of the wrong shape is refused naming the field and how to rebuild it; the
    CLI says it in one line with exit 2."""
    path = done / "manifest.json"
    if isinstance(manifest, dict):
        m = json.loads(path.read_text())
        m.update(manifest)
        path.write_text(json.dumps(m))
    else:
        path.write_text(json.dumps(manifest) if not isinstance(manifest, str) else manifest)
    with pytest.raises(ConfigError, match="delete it and --resume again") as err:
        run_sweep(_spec(), done, resume=True)
    assert field in str(err.value)


def test_deleting_the_manifest_rebuilds_it_and_keeps_verified_chunks(reference, done):
    """The documented recovery: without manifest.json, --resume writes a new one from the spec
    and keeps every chunk file that verifies."""
    (done / "manifest.json").unlink()
    ran, runner = _counting()
    res = run_sweep(_spec(), done, resume=True, runner=runner)
    assert ran == [] and res.chunks_rejected == 0
    assert json.loads((done / "manifest.json").read_text())["spec_hash"] == _spec().spec_hash
    assert _files(done) == _files(reference)


def test_folders_and_files_in_the_wrong_place_are_refused(done):
    """A chunk file replaced by a folder, or chunks/ replaced by a file: a named refusal
    (nothing of the user's is deleted)."""
    chunk = done / "chunks" / "chunk-000001.json"
    chunk.unlink()
    chunk.mkdir()
    with pytest.raises(ConfigError, match=r"chunk-000001\.json = 'a folder'"):
        run_sweep(_spec(), done, resume=True)
    assert chunk.is_dir()
    shutil.rmtree(done / "chunks")
    (done / "chunks").write_text("not a folder")
    with pytest.raises(ConfigError, match="chunks = 'a file': must be a folder"):
        run_sweep(_spec(), done, resume=True)


def test_cli_damaged_resume_is_one_line_exit_2(done, tmp_path, capsys):
    """`l1track sweep --resume` on a damaged folder: exit 2, one line, no traceback."""
    spec = tmp_path / "spec.toml"
    spec.write_text(
        "[sweep]\nchunk_size = 2\n[base]\nflight = { duration_s = 2.0, settle_s = 0.5 }\n"
        'trajectory = { type = "hover" }\n[grid]\n'
        '"controller.kind" = ["baseline", "adaptive"]\n"flight.seed" = [0, 1]\n'
    )
    (done / "manifest.json").write_text('{"spec_hash": 5}')
    assert main(["sweep", str(spec), "--out", str(done), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "spec_hash = 5" in err


def test_enormous_grid_is_refused_before_expansion(tmp_path, capsys):
    """A grid of 4 x 10^9 flights is refused at once with its size and the limit, and
    leaves no folder; --max-flights raises the limit."""
    grid = {"flight": {"seed": list(range(1000))}, "controller": {"kind": ["baseline"] * 2}}
    grid["trajectory"] = {"omega_rad_s": [1.0] * 2000, "radius_m": [1.0] * 1000}
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"1 x 1000 x 2 x 2000 x 1000 = 4e\+09 flights"):
        sweep_from_dict({"grid": grid}, build_config=config_from_dict)
    assert time.perf_counter() - t0 < 5.0  # refused before expanding anything
    spec = tmp_path / "big.toml"
    spec.write_text(f'[grid]\n"flight.seed" = {list(range(2000))}\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--max-flights", "1000"]) == 2
    err = capsys.readouterr().err
    assert "2e+03 flights exceed the limit of 1000" in err and err.count("\n") == 1
    assert not out.exists()
    ok = sweep_from_dict({"grid": {"flight": {"seed": [0, 1]}}}, build_config=config_from_dict)
    assert len(ok.flights) == 2
    with pytest.raises(ConfigError, match="limit of 1"):
        sweep_from_dict(
            {"grid": {"flight": {"seed": [0, 1]}}}, build_config=config_from_dict, max_flights=1
        )
