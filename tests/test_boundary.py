"""Hostile input at the boundary (issue 28, items 6 and 9): the right answer or one `error:` line, never a traceback,
never a silently wrong number.

Property-based (hypothesis) over the input kinds that cross the boundary (numbers with units, logs, pipeline
specs, coefficient files, JSON text), plus one regression test per known case of the issue that belongs to the
boundary: a log in bar and masses in t (filter, identify), strokes in mm (eval), gravity = nan / inf in a spec,
an integer exponent hundreds of digits long (eval, export, filter), a 100 MB coefficient file, a version-2 file
carrying version-1 coefficients, a crane name '..', an unbounded simulate.
The CLI cases run in-process (``freqmap.cli.main``): the same code path as the console script, without the
1-2 s interpreter start of a subprocess.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from freqmap._checks import INT_MAX_DIGITS, check_finite_tree, parse_json_text
from freqmap.cli import invoke
from freqmap.errors import FreqmapError, ValidationError
from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata, save_coeffs, validate_coeffs
from freqmap.paths import DATA_DIR, PIPELINES_DIR, REFERENCE_DIR
from freqmap.quantities import UNITS, check_log_columns, check_value, convert_units, crane_ranges
from freqmap.runtime import FrequencyMap
from freqmap.sweep import parse_spec
from freqmap.variants import load_crane

LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"
QUICK = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def crane():
    return load_crane("tj71f72")


@pytest.fixture(scope="module")
def coeffs_doc():
    table = read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv")
    fit = fit_surface(table, crane="tj71f72", extension_jib_stroke_range_m=(0.2, 0.59), extension_range_m=(0.0, 1.25))
    return coeffs_from_fit(fit, source_sha256="0" * 64)


@pytest.fixture(scope="module")
def coeffs_path(coeffs_doc, tmp_path_factory):
    return save_coeffs(coeffs_doc, tmp_path_factory.mktemp("c") / "tj71f72.json")


def _cli(capsys, *argv) -> tuple[int, str, str]:
    """Run the freqmap CLI in-process: (exit code, stdout, stderr)."""
    return tuple(invoke(*argv))


def _one_error_line(res, *parts):
    rc, _out, err = res
    assert rc == 2, res
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for p in parts:
        assert p in lines[0], lines[0]


# ----------------------------------------------------------------------------------------------- properties
@QUICK
@given(field=st.sampled_from(["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg", "lift_pressure_a_pa"]),
       value=st.floats(allow_nan=True, allow_infinity=True, width=64))
def test_a_number_is_accepted_in_range_or_refused_in_one_line(crane, field, value):
    q = crane_ranges(crane)[field]
    try:
        v = check_value(q, value, origin="--x: ")
    except ValidationError as e:
        msg = str(e)
        assert len(msg.splitlines()) == 1 and msg.startswith(f"--x: {field} = ")
        assert (not math.isfinite(value)) or not q.lo <= value <= q.hi or 0 < value < 10
        return
    assert v == value and q.lo <= v <= q.hi


@QUICK
@given(unit=st.sampled_from([("pressure", u) for u in UNITS["pressure"]] + [("mass", u) for u in UNITS["mass"]]),
       sign=st.sampled_from([1.0, -1.0]), rows=st.integers(50, 400))
def test_a_log_column_in_another_unit_or_sign_is_refused_or_right(crane, unit, sign, rows):
    """A log whose pressures or mass are written in another unit (or negated) is refused naming the column; read
    with the unit named (convert_units) it is the SI log again, bit for bit up to the factor."""
    kind, u = unit
    df = pd.read_csv(LOG).iloc[:rows]
    si = {"lift_pressure_a_pa": df["lift_pressure_a_pa"].to_numpy(), "lift_pressure_b_pa":
          df["lift_pressure_b_pa"].to_numpy()} if kind == "pressure" else {"tip_mass_kg": np.full(rows, 225.0)}
    f = UNITS[kind][u]
    written = {k: sign * v / f for k, v in si.items()}
    if f == 1.0 and sign > 0:
        check_log_columns(written, crane)
        return
    with pytest.raises(ValidationError) as e:
        check_log_columns(written, crane)
    assert len(str(e.value).splitlines()) == 1 and ("lift_pressure_a_pa" in str(e.value) or "tip_mass_kg" in str(e.value))
    if sign > 0:
        back = convert_units(written, **({"pressure_unit": u} if kind == "pressure" else {"mass_unit": u}))
        check_log_columns(back, crane)
        for k, v in si.items():
            assert np.allclose(back[k], v, rtol=1e-12)


_JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=5),
                     lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=4), c, max_size=4),
                     max_leaves=20)


@QUICK
@given(doc=_JSON)
def test_json_text_parses_or_is_refused_in_one_line(doc):
    text = json.dumps(doc)  # NaN and Infinity written as such: parsed, then refused by check_finite_tree
    got = parse_json_text(text, "f.json")
    assert json.dumps(got) == text
    try:
        check_finite_tree(got, "f.json")
    except ValidationError as e:
        assert str(e).startswith("f.json: field") and len(str(e).splitlines()) == 1
        assert "NaN" in text or "Infinity" in text or any(len(w.strip("-[]{}:, ")) >= INT_MAX_DIGITS
                                                          for w in text.split())


_SPEC_FIELDS = [("model", "fidelity", "gravity_m_s2"), ("model", "n_modes"), ("sweep", "chunk_points"),
                ("sweep", "mac_min"), ("fit", "mass_offset_kg"), ("grid", "tip_mass_kg")]


@QUICK
@given(where=st.sampled_from(_SPEC_FIELDS),
       value=st.sampled_from([math.nan, math.inf, -math.inf, 10**300, -(10**40), 1e308, -1.0, 0.0, "x", True, None]))
def test_a_spec_with_an_absurd_number_is_refused_in_one_line(where, value):
    doc = _spec_doc()
    t = doc
    for k in where[:-1]:
        t = t.setdefault(k, {})
    t[where[-1]] = [value] if where[0] == "grid" else value
    try:
        parse_spec(doc)
    except FreqmapError as e:
        assert len(str(e).splitlines()) == 1
        return
    # accepted: then every number in it is finite and JSON-safe (the grid hash and manifest are written as JSON)
    json.dumps(doc if value is None else {"v": value}, allow_nan=False)


def _spec_doc() -> dict:
    import tomllib

    return tomllib.loads((PIPELINES_DIR / "tj71f72.toml").read_text())


def _mutations(d: dict):
    """(description, mutated copy) pairs of a valid version-2 coefficient dictionary."""
    body = "maps", "vertical"
    yield "nan coefficient", ("coefficients", 0, 0), math.nan
    yield "huge int exponent", ("stage1_basis", "terms", 1, "exponents", 0), 10**400
    yield "huge float coefficient", ("coefficients", 1, 1), 1e300
    yield "string in box", ("validity_box", "lift_stroke_m", 0), "0.2"
    yield "box in mm", ("validity_box", "lift_stroke_m"), [185.0, 610.0]
    yield "negative f_min", ("f_min_hz",), -1.0
    yield "v1 keys beside v2", None, None
    del body


@pytest.mark.parametrize("case", range(7))
def test_a_damaged_coefficient_file_is_refused_in_one_line_or_evaluates_in_band(coeffs_doc, case):
    desc, path, value = list(_mutations(coeffs_doc))[case]
    d = copy.deepcopy(coeffs_doc)
    if path is None:
        d["coefficients"] = d["maps"]["vertical"]["coefficients"]  # a v1 field: must not be ignored silently
    else:
        t = d["maps"]["vertical"]
        for k in path[:-1]:
            t = t[k]
        t[path[-1]] = value
    for read in (lambda: validate_coeffs(copy.deepcopy(d)), lambda: FrequencyMap.from_dict(d),
                 lambda: FrequencyMap.from_dict(parse_json_text(json.dumps(d), "c.json"))):
        try:
            fm = read()
        except FreqmapError as e:
            assert len(str(e).splitlines()) == 1, desc
            continue
        if isinstance(fm, FrequencyMap):  # accepted: finite and in band everywhere
            f = fm.lowest_frequency_hz(0.33, 0.323, 300.0)
            assert math.isfinite(f) and fm.f_min_hz <= f <= fm.f_max_hz, desc
    with pytest.raises(FreqmapError):
        FrequencyMap.from_dict(d)


@QUICK
@given(seed=st.integers(0, 2**31 - 1))
def test_random_damage_to_a_coefficient_dict_never_raises_anything_but_freqmap_errors(coeffs_doc, seed):
    rng = np.random.default_rng(seed)
    d = copy.deepcopy(coeffs_doc)
    nodes = [(d["maps"]["vertical"], k) for k in d["maps"]["vertical"]] + [(d, k) for k in d]
    parent, key = nodes[int(rng.integers(len(nodes)))]
    parent[key] = [math.nan, 10**50, -1e300, "x", None, {}, [], True, 0.0][int(rng.integers(9))]
    try:
        fm = FrequencyMap.from_dict(d)
    except FreqmapError as e:
        assert len(str(e).splitlines()) == 1
        return
    f = fm.lowest_frequency_hz(float(rng.uniform(-1, 2)), float(rng.uniform(-1, 2)), float(rng.uniform(-1e3, 3e3)))
    assert math.isfinite(f) and fm.f_min_hz <= f <= fm.f_max_hz


def test_check_finite_tree_names_the_field():
    with pytest.raises(ValidationError, match=r"field 'a.b\[1\]' = nan"):
        check_finite_tree({"a": {"b": [1.0, math.nan]}}, "x.toml")
    with pytest.raises(ValidationError, match="integer of 301 digits"):
        check_finite_tree({"a": 10**300}, "x.toml")
    check_finite_tree({"a": [1, 2.5, "s", True, None, {"b": 10**14}]}, "x.toml")


# ----------------------------------------------------------------------------------- regressions (issue 28)
def test_regression_eval_strokes_in_mm(capsys, coeffs_path):
    _one_error_line(_cli(capsys, "eval", coeffs_path, "--lift-stroke", 330, "--jib-stroke", 323, "--mass", 225),
                    "lift_stroke_m = 330 m", "looks like mm")


def test_regression_filter_log_in_bar(capsys, coeffs_path, tmp_path):
    df = pd.read_csv(LOG)
    df[["lift_pressure_a_pa", "lift_pressure_b_pa"]] /= 1e5
    df.to_csv(tmp_path / "bar.csv", index=False)
    _one_error_line(_cli(capsys, "filter", coeffs_path, tmp_path / "bar.csv", "-o", tmp_path / "o.csv"),
                    "looks like bar", "--pressure-unit bar")
    assert not (tmp_path / "o.csv").exists()


def test_regression_identify_bar_and_tonnes(capsys, coeffs_path, tmp_path):
    df = pd.read_csv(LOG)
    df[["lift_pressure_a_pa", "lift_pressure_b_pa"]] /= 1e5
    df["tip_mass_kg"] = 0.225
    df.to_csv(tmp_path / "bar_t.csv", index=False)
    _one_error_line(_cli(capsys, "identify", coeffs_path, tmp_path / "bar_t.csv", "--out", tmp_path / "id"),
                    "looks like t")
    assert not (tmp_path / "id").exists()


@pytest.mark.parametrize("spec", ["tj71f72.toml", "tj71f72-3d.toml"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_regression_gravity_nan_or_inf_in_a_spec(capsys, tmp_path, value, spec):
    text = (PIPELINES_DIR / spec).read_text().replace("fidelity = {}", f"fidelity = {{ gravity_m_s2 = {value} }}")
    text = text.replace('crane = "tj71f72-calibrated"', 'crane = "tj71f72"')
    assert f"gravity_m_s2 = {value}" in text
    p = tmp_path / "g.toml"
    p.write_text(text)
    _one_error_line(_cli(capsys, "run", p), "model.fidelity.gravity_m_s2", "finite")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["eval", "export", "filter"])
def test_regression_huge_integer_exponent(capsys, coeffs_path, tmp_path, command):
    text = coeffs_path.read_text()
    i = text.index('"exponents"')
    j = text.index("[", i)
    k = text.index(",", j)
    p = tmp_path / "huge.json"
    p.write_text(text[: j + 1] + "1" + "0" * 400 + text[k:])
    args = {"eval": ["--lift-stroke", 0.33, "--jib-stroke", 0.323, "--mass", 225], "export": ["-o", tmp_path / "c.h"],
            "filter": [LOG, "-o", tmp_path / "o.csv"]}[command]
    _one_error_line(_cli(capsys, command, p, *args), "integer of 401 digits")


def test_regression_a_100_mb_coefficient_file_is_refused_before_reading(capsys, tmp_path):
    p = tmp_path / "big.json"
    with open(p, "wb") as fh:
        fh.truncate(100 * 2**20)  # sparse: no 100 MB written
    _one_error_line(_cli(capsys, "eval", p, "--lift-stroke", 0.33, "--jib-stroke", 0.323, "--mass", 225),
                    "104857600 bytes is more than a coefficient file may have")


def test_regression_version_2_file_with_version_1_coefficients(capsys, coeffs_doc, tmp_path):
    """Also for the version this freqmap writes (3.0): a version-1 field beside the maps is refused."""
    d = copy.deepcopy(coeffs_doc)
    d["coefficients"] = [[0.0] * 6] * 3
    p = tmp_path / "both.json"
    p.write_text(json.dumps(d))
    _one_error_line(_cli(capsys, "eval", p, "--lift-stroke", 0.33, "--jib-stroke", 0.323, "--mass", 225),
                    f"field 'coefficients': unknown key in a version-{d['schema_version'][0]} file")
    with pytest.raises(ValidationError, match="unknown key"):
        FrequencyMap.load(p)
    d["schema_version"] = "2.0"  # the case: a version-2 file
    p.write_text(json.dumps(d))
    with pytest.raises(ValidationError, match="field 'coefficients': unknown key in a version-2 file"):
        FrequencyMap.load(p)


def test_regression_crane_name_dotdot(capsys, coeffs_doc, tmp_path, monkeypatch):
    d = copy.deepcopy(coeffs_doc)
    d["crane"] = ".."
    p = tmp_path / "dots.json"
    p.write_text(json.dumps(d))
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    _one_error_line(_cli(capsys, "identify", p, LOG), "crane")
    assert not any(work.iterdir()) and not (tmp_path / "identify").exists()


def test_regression_simulate_above_the_step_budget(capsys, tmp_path):
    src = (PIPELINES_DIR / "scenarios" / "step_stop.toml").read_text()
    p = tmp_path / "long.toml"
    text = src.replace('pipeline = "../tj71f72.toml"', f'pipeline = "{PIPELINES_DIR / "tj71f72.toml"}"')
    text = text.replace('eigendata = "../../data/reference/thesis_appendix_a.csv"',
                        f'eigendata = "{REFERENCE_DIR / "thesis_appendix_a.csv"}"')
    p.write_text(text + "\n[integration]\nstep_s = 1e-4\n" if "[integration]" not in text else text)
    res = _cli(capsys, "simulate", p, "--controllers", "raw,ramp0.4,ramp0.8,af25,af20", "--duration", 600,
               "--out", tmp_path / "sim")
    _one_error_line(res, "30000000 integration steps", "--max-steps 30000000")
    assert not (tmp_path / "sim").exists()


def test_every_known_case_file_kind_has_a_size_limit():
    from freqmap._checks import FILE_SIZE_LIMITS

    assert set(FILE_SIZE_LIMITS) == {"coefficient file", "pipeline spec", "scenario", "crane variant", "log"}
    assert Path(LOG).stat().st_size < FILE_SIZE_LIMITS["log"]
