"""Provenance (issue 28, item 2): every file freqmap writes knows its inputs' sha256, code version, command, time."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from freqmap.paths import DATA_DIR, REFERENCE_DIR
from freqmap.provenance import changed_inputs, code_sha256, from_markdown, markdown_block, record

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"


def _run(*args, cwd=None):
    return subprocess.run([str(FREQMAP), *map(str, args)], capture_output=True, text=True, cwd=cwd)


def _cli(*args):
    """The freqmap CLI in-process (no 2 s interpreter start; the command line recorded is then pytest's)."""
    from freqmap.cli import invoke

    return invoke(*args)


def test_record_holds_inputs_code_command_and_time(tmp_path):
    f = tmp_path / "in.txt"
    f.write_bytes(b"abc")
    rec = record({"log": f, "none": None})
    assert rec["inputs"] == {"log": {"path": str(f), "sha256": hashlib.sha256(b"abc").hexdigest(), "bytes": 3}}
    assert len(rec["code_sha256"]) == 64 and rec["code_sha256"] == code_sha256()
    assert rec["created_utc"].endswith("Z") and "freqmap_version" in rec and "command_line" in rec
    assert code_sha256("model") != code_sha256("sweep")
    assert from_markdown("# report\n" + markdown_block(rec)) == rec
    assert changed_inputs(rec) == []
    f.write_bytes(b"abd")
    assert "has changed since" in changed_inputs(rec)[0]
    f.unlink()
    assert "missing" in changed_inputs(rec)[0]
    with pytest.raises(ValueError):
        record(created_utc="x")


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    d = tmp_path_factory.mktemp("prov")
    variant = d / "my.toml"
    variant.write_text((DATA_DIR / "cranes" / "tj71f72.toml").read_text())
    r = _run("fit", REFERENCE_DIR / "thesis_appendix_a.csv", "--crane", "tj71f72", "--variant", variant,
             "-o", d / "c.json")
    assert r.returncode == 0, r.stderr
    return d, variant


def test_coefficient_file_records_the_variant_sha256_and_info_prints_it(fitted):
    d, variant = fitted
    prov = json.loads((d / "c.json").read_text())["provenance"]
    assert prov["inputs"]["variant"]["sha256"] == hashlib.sha256(variant.read_bytes()).hexdigest()
    assert prov["inputs"]["eigendata"]["sha256"] == prov["source_sha256"]
    assert prov["command_line"].startswith("freqmap fit ") and prov["code_sha256"]
    r = _cli("info", d / "c.json", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["inputs_now"] == {"eigendata": "unchanged", "variant": "unchanged"}
    r = _cli("info", LOG)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "no freqmap provenance" in r.stderr


def test_eval_filter_export_warn_when_the_variant_changed(fitted, tmp_path):
    d, variant = fitted
    c = tmp_path / "c.json"
    c.write_bytes((d / "c.json").read_bytes())
    ok = _cli("eval", c, "--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass", "300")
    assert ok.returncode == 0 and "warning" not in ok.stderr
    variant.write_text(variant.read_text() + "\n# edited\n")
    try:
        for args in (("eval", c, "--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass", "300"),
                     ("export", c, "-o", tmp_path / "c.h"),
                     ("filter", c, LOG, "-o", tmp_path / "o.csv")):
            r = _cli(*args)
            assert r.returncode == 0, r.stderr
            assert f"warning: {c}: the variant file {variant} has changed since" in r.stderr, r.stderr
        assert "CHANGED" in _cli("info", c).stdout
    finally:
        variant.write_text(variant.read_text().replace("\n# edited\n", ""))


def test_every_file_of_a_run_knows_its_inputs(tmp_path, capsys):
    """`run` (analytic evaluator, a small grid): coeffs.json, eigendata.parquet and report.md carry the spec's and
    the variant's sha256; `freqmap info` reads each of them."""
    import tomllib

    from freqmap.paths import PIPELINES_DIR
    from freqmap.pipeline import parse_spec, run_pipeline

    spec_file = tmp_path / "spec.toml"
    spec_file.write_text((PIPELINES_DIR / "tj71f72.toml").read_text())
    doc = tomllib.loads(spec_file.read_text())
    doc["model"] = {"evaluator": "analytic", "n_modes": 2, "fidelity": {}}
    doc["grid"] = {"lift_stroke_m": [0.185, 0.33, 0.49, 0.61], "jib_stroke_m": [0.134, 0.323, 0.59, 0.73],
                   "extension_m": [0.0], "tip_mass_kg": [0, 400, 800]}
    out = tmp_path / "out"
    run_pipeline(parse_spec(doc, str(spec_file), tmp_path), out_dir=out, workers=1)
    want = hashlib.sha256(
        (DATA_DIR / "cranes" / "tj71f72-calibrated.toml").read_bytes()).hexdigest()
    for f in ("coeffs.json", "eigendata.parquet", "report.md"):
        r = _cli("info", out / f, "--json")
        assert not r.returncode, r.stderr
        doc = json.loads(r.stdout)
        inputs = doc["provenance"]["inputs"]
        assert inputs["variant"]["sha256"] == want, f
        assert inputs["spec"]["sha256"] == hashlib.sha256(spec_file.read_bytes()).hexdigest(), f
        assert set(doc["inputs_now"].values()) == {"unchanged"}, (f, doc["inputs_now"])
