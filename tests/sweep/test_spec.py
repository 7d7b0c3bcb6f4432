"""Pipeline specs: grid axes, default (thesis) grids, shipped specs, field-naming errors, crane paths.

The spec is read here as the pipeline reads it (:func:`freqmap.pipeline.parse_spec`: the ``[fit]`` basis names
checked too); :func:`freqmap.sweep.parse_spec` is the same parser without the fit's vocabulary.
"""

from __future__ import annotations

import pytest
from _sweep_cases import small_doc

import freqmap.sweep
from freqmap.errors import ValidationError
from freqmap.pipeline import load_spec, parse_spec
from freqmap.sweep.grid import AXES
from freqmap.sweep.spec import THESIS_GRIDS, parse_axis


def test_parse_axis_list_and_range():
    assert parse_axis([0.3, 0.1, 0.2], "g") == (0.1, 0.2, 0.3)
    assert parse_axis({"start": 0.0, "stop": 1.0, "count": 5}, "g") == (0.0, 0.25, 0.5, 0.75, 1.0)
    assert parse_axis({"start": 2.0, "stop": 2.0, "count": 1}, "g") == (2.0,)


def test_default_grids_are_the_thesis_appendix_a_grids():
    for name in ("patu655", "tj71f72", "tj71f100"):
        s = parse_spec({"crane": name})
        for a in AXES:
            assert list(getattr(s.grid, a)) == sorted(THESIS_GRIDS[name][a])
    assert parse_spec({"crane": "patu655"}).grid.n_points == 9 * 5 * 3
    assert parse_spec({"crane": "tj71f100"}).grid.shape == (4, 5, 4, 5)


def test_shipped_pipeline_specs_load(repo_dir):
    for name in ("patu655", "tj71f72", "tj71f100"):
        s = load_spec(repo_dir / "pipelines" / f"{name}.toml")
        assert s.crane_name == f"{name}-calibrated"  # the shipped pipelines use the calibrated variants
        assert s.out_dir.endswith(f"out/{name}")
        for a in AXES:
            assert list(getattr(s.grid, a)) == sorted(THESIS_GRIDS[name][a])


@pytest.mark.parametrize(
    "doc, needles",
    [
        ({"crane": "tj71f72", "colour": 1}, ["'colour'", "unknown key", "crane"]),
        ({"crane": "nosuch"}, ["'crane'", "'nosuch'", "tj71f72"]),
        ({}, ["'crane'", "missing"]),
        (small_doc(grid={"lift_stroke": [0.2]}), ["grid.lift_stroke", "unknown key", "lift_stroke_m"]),
        (small_doc(grid={"jib_stroke_m": {"start": 0.1, "stop": 0.5}}), ["grid.jib_stroke_m", "count"]),
        (small_doc(grid={"jib_stroke_m": {"start": 0.5, "stop": 0.1, "count": 3}}), ["grid.jib_stroke_m", "stop"]),
        (small_doc(grid={"jib_stroke_m": {"start": 0.1, "stop": 0.5, "count": 2.5}}), ["count", "2.5", "integer"]),
        (small_doc(grid={"tip_mass_kg": [0, "heavy"]}), ["grid.tip_mass_kg[1]", "'heavy'", "number"]),
        (small_doc(grid={"tip_mass_kg": [0, 200, 200]}), ["grid.tip_mass_kg", "duplicate", "200"]),
        (small_doc(grid={"tip_mass_kg": []}), ["grid.tip_mass_kg", "at least one"]),
        (small_doc(grid={"lift_stroke_m": [2.0, 3.0]}), ["grid.lift_stroke_m", "0.185", "0.61"]),
        (small_doc(model={"evaluator": "magic"}), ["model.evaluator", "'magic'", "analytic", "exudyn"]),
        (small_doc(model={"n_modes": 0}), ["model.n_modes", "0", "[1, 50]"]),
        (small_doc(model={"fidelity": 3}), ["model.fidelity", "table"]),
        (small_doc(sweep={"chunk_points": 0}), ["sweep.chunk_points", "0"]),
        (small_doc(sweep={"mac_min": 1.5}), ["sweep.mac_min", "1.5", "[0, 1]"]),
        (small_doc(sweep={"chunk_size": 3}), ["sweep.chunk_size", "unknown key", "chunk_points"]),
        (small_doc(fit={"stage1_basis": "cubic-spline"}), ["fit.stage1_basis", "cubic-spline"]),
        (small_doc(fit={"mass_offset_kg": -5}), ["fit.mass_offset_kg", "-5"]),
        (small_doc(fit={"exclude_glitches": "yes"}), ["fit.exclude_glitches", "'yes'", "true or false"]),
        (small_doc(output={"out_dir": ""}), ["output.out_dir"]),
        ({**small_doc(), "spec_version": "2.0"}, ["spec_version", "2.0"]),
    ],
)
def test_bad_specs_are_rejected_with_field_value_and_allowed(doc, needles):
    with pytest.raises(ValidationError) as ei:
        parse_spec(doc, origin="spec.toml")
    msg = str(ei.value)
    assert msg.startswith("spec.toml")
    for n in needles:
        assert n in msg, (n, msg)


def test_spec_file_resolves_crane_path_relative_to_the_spec(tmp_path, repo_dir):
    (tmp_path / "cr").mkdir()
    (tmp_path / "cr" / "mine.toml").write_bytes((repo_dir / "data/cranes/tj71f72.toml").read_bytes())
    (tmp_path / "p.toml").write_text('crane = "cr/mine.toml"\n[grid]\ntip_mass_kg = [0, 100]\n')
    s = load_spec(tmp_path / "p.toml")
    assert s.crane_ref == str((tmp_path / "cr" / "mine.toml").resolve())
    (tmp_path / "q.toml").write_text('crane = "cr/missing.toml"\n')
    with pytest.raises(ValidationError, match="missing.toml"):
        load_spec(tmp_path / "q.toml")
    (tmp_path / "r.toml").write_text('crane = "tj71f72"\n[grid\n')
    with pytest.raises(ValidationError, match="not valid TOML"):
        load_spec(tmp_path / "r.toml")


def test_sweep_parser_checks_basis_names_only_when_given_the_fits_check():
    """The sweep does not import the fit: without ``check_basis`` a basis name must be a string, nothing more;
    with it the result equals the pipeline's parse."""
    doc = small_doc(fit={"stage1_basis": "cubic-spline"})
    assert freqmap.sweep.parse_spec(doc).fit["stage1_basis"] == "cubic-spline"
    with pytest.raises(ValidationError, match="fit.stage2_basis"):
        freqmap.sweep.parse_spec(small_doc(fit={"stage2_basis": 2}), origin="spec.toml")
    seen = []
    freqmap.sweep.parse_spec(small_doc(fit={"stage2_basis": "thesis"}), check_basis=lambda *a: seen.append(a))
    assert seen == [(2, "thesis")]
    assert freqmap.sweep.parse_spec(small_doc()) == parse_spec(small_doc())


def test_resolve_crane_ref_names_and_paths(tmp_path, repo_dir):
    assert freqmap.sweep.resolve_crane_ref("tj71f72", tmp_path, "x.toml") == "tj71f72"
    (tmp_path / "mine.toml").write_bytes((repo_dir / "data/cranes/tj71f72.toml").read_bytes())
    assert freqmap.sweep.resolve_crane_ref("mine.toml", tmp_path, "x.toml") == str((tmp_path / "mine.toml").resolve())
    with pytest.raises(ValidationError, match=r"x.toml: field 'crane' = 'nosuch'.*tj71f72"):
        freqmap.sweep.resolve_crane_ref("nosuch", tmp_path, "x.toml")
