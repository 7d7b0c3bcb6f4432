"""Work that cannot finish, or is not what it claims, is refused before anything is allocated or computed:
huge grids, evaluator strings that name no evaluator factory, invalid UTF-8 spec files, --resume with --restart."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from _sweep_cases import small_doc

from freqmap.errors import FreqmapError, ValidationError
from freqmap.sweep import load_spec, parse_spec, run_sweep
from freqmap.sweep.spec import MAX_GRID_POINTS, check_grid_size

FREQMAP = str(Path(sys.executable).parent / "freqmap")


def test_a_grid_above_the_limit_is_refused_with_count_time_and_disk_before_any_axis_is_built():
    doc = small_doc(grid={"lift_stroke_m": {"start": 0.2, "stop": 0.6, "count": 100_000},
                          "jib_stroke_m": {"start": 0.2, "stop": 0.7, "count": 100_000}})
    t0 = time.perf_counter()
    with pytest.raises(ValidationError) as e:
        parse_spec(doc)
    msg = str(e.value)
    # 3 masses x 1 extension x 1e5 x 1e5 = 3e10 points, at 0.035 s per point (exudyn cost; analytic here)
    assert "30,000,000,000 points" in msg and f"{MAX_GRID_POINTS:,}" in msg
    assert "core-hours" in msg and "GB" in msg
    assert time.perf_counter() - t0 < 1.0  # nothing of that size was built


def test_point_count_is_exact_python_int_arithmetic_beyond_int64():
    counts = dict.fromkeys(("tip_mass_kg", "extension_m", "lift_stroke_m", "jib_stroke_m"), 10_000_000)
    with pytest.raises(ValidationError, match="10,000,000,000,000,000,000,000,000,000 points"):
        check_grid_size(counts, "exudyn")  # 1e28: an int64 product would have wrapped around
    assert check_grid_size({"a": 10, "b": 1000}, "exudyn") == 10_000


def test_a_count_above_the_per_axis_limit_is_refused():
    with pytest.raises(ValidationError, match=r"grid.jib_stroke_m.count.*10000000"):
        parse_spec(small_doc(grid={"jib_stroke_m": {"start": 0.2, "stop": 0.7, "count": 10_000_000}}))


@pytest.mark.parametrize("evaluator, needle", [("math:sqrt", "not an evaluator factory"),
                                               ("builtins:dict", "not an evaluator factory"),
                                               ("os:getcwd", "cannot be called as factory")])
def test_an_importable_callable_that_is_no_evaluator_factory_is_refused_before_the_sweep(tmp_path, evaluator, needle):
    spec = parse_spec(small_doc(model={"evaluator": evaluator}))
    with pytest.raises(ValidationError, match=needle):
        run_sweep(spec, out_dir=tmp_path / "out", workers=1)
    assert not (tmp_path / "out").exists()  # refused before the output folder was touched


def test_cli_refuses_math_sqrt_in_one_line(tmp_path):
    p = tmp_path / "spec.toml"
    p.write_text('crane = "tj71f72"\n[model]\nevaluator = "math:sqrt"\n[output]\nout_dir = "o"\n', encoding="utf-8")
    r = subprocess.run([FREQMAP, "sweep", str(p), "--workers", "1"], capture_output=True, text=True, timeout=60,
                       cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "math:sqrt" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


@pytest.mark.parametrize("factory, needle", [("factory_returning_a_number", "not an evaluator"),
                                             ("factory_of_junk_results", "not an evaluator result")])
def test_a_factory_that_returns_no_evaluator_aborts_at_the_first_point(tmp_path, factory, needle):
    spec = parse_spec(small_doc(model={"evaluator": f"_sweep_cases:{factory}"}))
    with pytest.raises(ValidationError, match=needle):
        run_sweep(spec, out_dir=tmp_path, workers=1)
    assert not list((tmp_path / "eigendata.parts").glob("chunk-*.parquet"))  # no chunk of junk written


def test_invalid_utf8_in_a_spec_is_one_clear_error(tmp_path):
    p = tmp_path / "spec.toml"
    p.write_bytes(b'crane = "tj71f72"\n# caf\xe9 in Latin-1\n')
    with pytest.raises(ValidationError, match="not UTF-8"):
        load_spec(p)
    r = subprocess.run([FREQMAP, "run", str(p)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "UTF-8" in r.stderr


def test_resume_and_restart_together_are_refused(tmp_path):
    with pytest.raises(FreqmapError, match="exclude each other"):
        run_sweep(parse_spec(small_doc()), out_dir=tmp_path, workers=1, resume=True, restart=True)
