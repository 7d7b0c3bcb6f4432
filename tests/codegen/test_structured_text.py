"""`freqmap export --format st`: the Structured Text parses with blark (an IEC 61131-3 parser) and, run by the
tests' interpreter (st_exec), computes the runtime's numbers: the map as FrequencyMap, the low-pass as
AdaptiveLowPass2, the shaper as InputShaper, sample for sample."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import st_exec
from blark.parse import parse_source_code

from freqmap._io import sha256_file
from freqmap.codegen.structured_text import export_structured_text
from freqmap.errors import ValidationError
from freqmap.runtime import AdaptiveLowPass2, FrequencyMap, InputShaper


def _parse(text: str) -> list[str]:
    r = parse_source_code(text)
    assert r.exception is None, r.exception
    return [str(item.name) for item in r.transform().items]


@pytest.mark.slow  # blark's Earley parser: 2-5 s per generated file (more on a loaded host)
@pytest.mark.parametrize("precision, shaper", [("float64", None), ("float32", "zvd")])
def test_parses_with_blark(two_maps, precision, shaper):
    text = export_structured_text(two_maps, prefix="boom", shaper=shaper, precision_name=precision)
    if shaper is None:
        assert _parse(text) == ["FB_boom_F1", "FB_boom_F_LATERAL", "FB_boom_LowPass", "FB_boom_CommandFilter"]
    else:  # the map blocks are the same text as in float64 but for the type: parse the shaper and the top block
        part = text[text.index("(* Input shaper"):]
        assert _parse(part) == ["FB_boom_Shaper", "FB_boom_CommandFilter"]
        assert " : REAL" in text and " LREAL" not in text


def test_blark_refuses_broken_text(patu):
    """The parse check can fail: the map's block with one END_IF removed is refused (the block alone parses)."""
    text = export_structured_text(patu)
    block = text[:text.index("(* Adaptive low-pass")]
    assert parse_source_code(block.replace("END_IF;", "", 1)).exception is not None


def test_real_and_lreal_declarations(patu):
    lreal = export_structured_text(patu)
    real = export_structured_text(patu, precision_name="float32")
    assert " : LREAL" in lreal and " : REAL" not in lreal
    assert " : REAL" in real and " : LREAL" not in real
    assert "Precision: float32 (REAL)" in real


def test_map_block_is_the_runtime_map(two_maps):
    """Random points inside and outside the box, both maps: f to 1e-13 relative, clamped as the runtime's mask."""
    fbs = st_exec.load(export_structured_text(two_maps))
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.1, 0.8, 300), rng.uniform(-0.1, 0.9, 300), rng.uniform(-100, 900, 300),
                           rng.choice([0.0, 0.3, 1.0], 300)])
    for fam, name in (("vertical", "FB_patu655_F1"), ("lateral", "FB_patu655_F_LATERAL")):
        fm, fb = FrequencyMap.from_dict(two_maps, fam), fbs[name]()
        got = [(o.f_hz, o.clamped) for o in (fb(lift_stroke_m=a, jib_stroke_m=b, tip_mass_kg=c, extension_m=e)
                                             for a, b, c, e in pts)]  # one instance: read its outputs at once
        f, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
        np.testing.assert_allclose([g[0] for g in got], f, rtol=1e-13, atol=0)
        np.testing.assert_array_equal([g[1] for g in got], mask)
        assert 0 < mask.sum() < len(mask)
    out = fbs["FB_patu655_F1"]()(lift_stroke_m=math.nan, jib_stroke_m=0.3, tip_mass_kg=100.0, extension_m=0.0)
    assert out.fault and out.f_hz == FrequencyMap.from_dict(two_maps).f_min_hz


def _commands(n: int = 900):
    """A step, a ramp back through zero, f1 jumping between 0.9, 3.1 Hz and above the Nyquist guard at 10 ms."""
    k = np.arange(n)
    u = np.where(k < 300, 1.0, np.where(k < 600, 1.0 - (k - 300) / 100.0, -2.0))
    f1 = np.select([k % 97 < 40, k % 97 < 80], [0.9, 3.1], 40.0)
    return u, f1


@pytest.mark.parametrize("h", [0.001, 0.01])
def test_lowpass_block_is_adaptive_lowpass2(patu, h):
    fb = st_exec.load(export_structured_text(patu))["FB_patu655_LowPass"]()
    ref = AdaptiveLowPass2(h)
    u, f1 = _commands()
    got = np.array([fb(command=a, f1_hz=b, sample_time_s=h).output for a, b in zip(u, f1, strict=True)])
    want = np.array([ref.step(a, b) for a, b in zip(u, f1, strict=True)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    assert np.ptp(want) > 1.0
    held = fb(command=math.inf, f1_hz=1.0, sample_time_s=h)
    assert held.fault and held.output == got[-1]


def test_lowpass_block_in_real_follows_the_double_filter(patu):
    """REAL (float32) arithmetic: within 1e-5 of the double filter over the same commands (step size 1)."""
    fb = st_exec.load(export_structured_text(patu, precision_name="float32"))["FB_patu655_LowPass"]()
    ref = AdaptiveLowPass2(0.01)
    u, f1 = _commands()
    got = np.array([float(fb(command=a, f1_hz=b, sample_time_s=0.01).output) for a, b in zip(u, f1, strict=True)])
    want = np.array([ref.step(a, b) for a, b in zip(u, f1, strict=True)])
    assert isinstance(fb.y, np.float32)
    assert np.max(np.abs(got - want)) < 1e-5


@pytest.mark.parametrize("kind", ["zv", "2hump_ei"])
def test_shaper_block_is_input_shaper(patu, kind):
    fb = st_exec.load(export_structured_text(patu, shaper=kind))["FB_patu655_Shaper"]()
    ref = InputShaper(0.01, kind, zeta=0.015, min_f1_hz=FrequencyMap.from_dict(patu).f_min_hz)
    u, f1 = _commands()
    f1 = np.where(f1 > 10, 0.2, f1)  # below f_min_hz: limited there
    got = np.array([fb(command=a, f1_hz=b, sample_time_s=0.01).output for a, b in zip(u, f1, strict=True)])
    want = np.array([ref.step(a, b) for a, b in zip(u, f1, strict=True)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert fb(command=0.0, f1_hz=1.0, sample_time_s=1e-4).fault  # shorter than the buffer is declared for


def test_command_filter_schedules_every_channel_on_its_map(two_maps):
    fbs = st_exec.load(export_structured_text(two_maps))
    top = fbs["FB_patu655_CommandFilter"]()
    fv, fl = FrequencyMap.from_dict(two_maps), FrequencyMap.from_dict(two_maps, "lateral")
    lift, slew = AdaptiveLowPass2(0.01), AdaptiveLowPass2(0.01)
    for k in range(200):
        x, m = 0.1 + 0.002 * k, 50.0 + 3.0 * k
        out = top(joystick_lift_v=2.0, joystick_jib_v=0.0, joystick_slew_v=-1.0, lift_stroke_m=x, jib_stroke_m=0.3,
                  tip_mass_kg=m, extension_m=0.0, sample_time_s=0.01)
        f1, f_lat = fv.lowest_frequency_hz_scalar(x, 0.3, m), fl.lowest_frequency_hz_scalar(x, 0.3, m)
        assert out.f1_hz == pytest.approx(f1, rel=1e-13) and out.f_lateral_hz == pytest.approx(f_lat, rel=1e-13)
        assert out.lift_valve_v == pytest.approx(lift.step(2.0, f1), abs=1e-12)
        assert out.slew_valve_v == pytest.approx(slew.step(-1.0, f_lat), abs=1e-12)
    assert out.jib_valve_v == 0.0 and not out.fault


def test_names_reaching_the_code_are_sanitised(patu):
    d = copy.deepcopy(patu)
    d["crane"] = "tj71f72--calibrated"
    assert "FB_tj71f72_calibrated_F1" in export_structured_text(d)
    d["crane"] = "7x"
    assert "FUNCTION_BLOCK FB_c_7x_F1" in export_structured_text(d)
    for bad in ("a__b", "b_", "_a", "a*b", "x" * 41):
        with pytest.raises(ValidationError, match="Structured Text prefix"):
            export_structured_text(patu, prefix=bad)
    d = copy.deepcopy(patu)
    d["provenance"]["created_utc"] = "now *) FUNCTION_BLOCK evil (* "
    text = export_structured_text(d)
    head = text[: text.index("*)") + 2]
    assert "FUNCTION_BLOCK evil" in head  # inside the opening comment, which it cannot close
    assert "evil" not in text[len(head):] and "FB_evil" not in st_exec.load(text)


def test_cli_writes_the_same_text_with_version_and_sha(tmp_path, cli):
    import json

    import freqmap
    from freqmap.paths import DATA_DIR

    src = DATA_DIR / "maps" / "patu655-appendix-a.json"
    out = tmp_path / "crane.st"
    code, _, err = cli("export", str(src), "--format", "st", "--precision", "float32", "--shaper", "ei", "-o", str(out))
    assert code == 0, err
    text = out.read_text()
    assert text == export_structured_text(json.loads(src.read_text()), shaper="ei", precision_name="float32",
                                          coeffs_sha256=sha256_file(src))
    assert f"freqmap {freqmap.__version__} from the coefficient file with sha256 {sha256_file(src)}" in text
    code, _, err = cli("export", str(src), "--format", "st", "--precision", "float16")
    # a value outside the choices --help lists: a usage error (error + hint)
    assert code == 2 and err.startswith("error: Invalid value for '--precision': 'float16' is not one of 'float64', "
                                        "'float32'.")
