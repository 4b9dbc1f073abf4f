"""Configuration validation: every bad input is one ConfigError line naming its field."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest

from mcvesicle import parameters as par
from mcvesicle.config import Config, load_config, parse_config
from mcvesicle.errors import ConfigError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

BASE: dict[str, Any] = {
    "engine": "theory",
    "physics": {"reduced_area": 0.99, "viscosity_ratio": 1.0, "capillary": 0.01},
    "membrane": {"bending": [{"mode": 2, "amplitude": 0.008, "phase": 0.0}]},
    "numerics": {"t_end": 1.0, "dt": 0.01},
}
PAPER: dict[str, Any] = {"paper": {"eps": 0.01, "Q": 3.0, "C": 1.0, "kappa_bar": 0.8}}


def with_(dotted: str, value: Any, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """A deep copy of ``base`` with one dotted key set (tables created as needed)."""
    data = copy.deepcopy(BASE if base is None else base)
    *head, last = dotted.split(".")
    node = data
    for key in head:
        node = node.setdefault(key, {})
    node[last] = value
    return data


def without(key: str) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    del data[key]
    return data


NAN, INF = math.nan, math.inf

# id -> (configuration mapping, text naming the field, text saying what is allowed)
BAD: dict[str, tuple[dict[str, Any], str, str]] = {
    "reduced_area_zero": (
        with_("physics.reduced_area", 0.0),
        "physics.reduced_area",
        "greater than 0",
    ),
    "reduced_area_above_one": (
        with_("physics.reduced_area", 1.5),
        "physics.reduced_area",
        "less than or equal to 1",
    ),
    "reduced_area_negative": (
        with_("physics.reduced_area", -0.1),
        "physics.reduced_area",
        "greater than 0",
    ),
    "viscosity_ratio_zero": (
        with_("physics.viscosity_ratio", 0.0),
        "physics.viscosity_ratio",
        "greater than 0",
    ),
    "viscosity_ratio_negative": (
        with_("physics.viscosity_ratio", -2.0),
        "physics.viscosity_ratio",
        "greater than 0",
    ),
    "capillary_zero": (with_("physics.capillary", 0.0), "physics.capillary", "greater than 0"),
    "nan_reduced_area": (with_("physics.reduced_area", NAN), "physics.reduced_area", "finite"),
    "inf_capillary": (with_("physics.capillary", INF), "physics.capillary", "finite"),
    "nan_bending_amplitude": (
        with_("membrane.bending", [{"mode": 2, "amplitude": NAN}]),
        "membrane.bending.0.amplitude",
        "finite",
    ),
    "inf_t_end": (with_("numerics.t_end", INF), "numerics.t_end", "finite"),
    "minus_inf_inclination": (with_("initial.inclination", -INF), "initial.inclination", "finite"),
    "nan_paper_eps": (with_("paper.eps", NAN, PAPER), "paper.eps", "finite"),
    "bending_not_positive": (
        with_("membrane.bending", [{"mode": 2, "amplitude": 1.2}]),
        "membrane: bending",
        "must stay positive",
    ),
    "bending_mode_zero": (
        with_("membrane.bending", [{"mode": 0, "amplitude": 0.1}]),
        "membrane.bending.0.mode",
        "greater than or equal to 1",
    ),
    "unknown_top_level_key": (with_("solver", "fast"), "solver", "unknown key"),
    "unknown_nested_key": (with_("physics.shear_rate", 1.0), "physics.shear_rate", "unknown key"),
    "unknown_key_in_paper": (with_("paper.Ca", 0.1, PAPER), "paper.Ca", "unknown key"),
    "misspelt_required_key": (
        {"physics": {"reduced_aera": 0.9, "capillary": 1.0}},
        "physics.reduced_aera",
        "unknown key (did you mean reduced_area?)",
    ),
    "misspelt_optional_key": (with_("numerics.tt_end", 1.0), "numerics.tt_end",
                              "did you mean t_end?"),
    "misspelt_paper_key": (with_("paper.lamda", 2.0, PAPER), "paper.lamda",
                           "did you mean lambda?"),
    "missing_physics": (without("physics"), "physics", "required field is missing"),
    "missing_capillary": (
        {"physics": {"reduced_area": 0.9}},
        "physics.capillary",
        "required field is missing",
    ),
    "string_for_float": (with_("physics.capillary", "small"), "physics.capillary", "number"),
    "quoted_number_for_float": (
        with_("physics.reduced_area", "0.9"),
        "physics.reduced_area",
        "expected a number",
    ),
    "bool_for_int": (with_("numerics.points", True), "numerics.points", "expected a number"),
    "table_for_physics": (with_("physics", [1, 2]), "physics", "valid dictionary"),
    "engine_unknown": (with_("engine", "lattice_boltzmann"), "engine",
                       "'theory', 'bim' or 'levelset'"),
    "closure_unknown": (
        with_("numerics.closure", "magic"),
        "numerics.closure",
        "'area' or 'paper'",
    ),
    "points_odd": (with_("numerics.points", 63), "numerics: points", "must be even"),
    "points_too_few": (with_("numerics.points", 4), "numerics.points", "greater than or equal"),
    "dt_exceeds_t_end": (with_("numerics.dt", 2.0), "numerics: dt", "must not exceed t_end"),
    "paper_with_physics": (
        {**PAPER, "physics": BASE["physics"]},
        "[physics]",
        "either [paper] or [physics]",
    ),
    "paper_with_membrane": (
        {**PAPER, "membrane": BASE["membrane"]},
        "[membrane]",
        "either [paper] or [membrane]",
    ),
    "paper_both_kappa": (
        with_("paper.kappa_bar_over_C", 0.8, PAPER),
        "paper: ",
        "exactly one of kappa_bar and kappa_bar_over_C",
    ),
    "paper_no_kappa": (
        {"paper": {"eps": 0.01, "C": 1.0}},
        "paper: ",
        "exactly one of kappa_bar and kappa_bar_over_C",
    ),
    "paper_eps_q_too_large": (
        with_("paper.eps", 0.3, PAPER),
        "paper: eps*Q",
        "need eps*Q < 0.8165",
    ),
    "theory_extensional": (
        with_("physics.flow", "extensional"),
        "physics.flow",
        "supports only 'shear'",
    ),
    "theory_reduced_area_one": (
        with_("physics.reduced_area", 1.0),
        "physics.reduced_area",
        "value below 1",
    ),
    "modes_below_material_mode": (
        with_("numerics.modes", 3, with_("membrane.bending", [{"mode": 4, "amplitude": 0.1}])),
        "numerics.modes",
        ">= the highest mode used (4)",
    ),
    "rtol_too_loose": (with_("numerics.rtol", 0.5), "numerics.rtol", "less than 0.01"),
    "order_three": (with_("numerics.order", 3), "numerics.order", "1 or 2"),
    "save_every_zero": (with_("output.save_every", 0), "output.save_every", "greater than"),
}


def assert_one_line(err: ConfigError, field: str, allowed: str) -> None:
    message = str(err)
    assert "\n" not in message and message.strip() == message and message
    assert field in message, message
    assert allowed in message, message


def test_enough_distinct_bad_cases() -> None:
    assert len(BAD) >= 25


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_is_one_line_naming_the_field(case: str) -> None:
    data, field, allowed = BAD[case]
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    assert_one_line(info.value, field, allowed)


def test_bases_are_valid() -> None:
    # The bad cases differ from these valid mappings by exactly one change.
    assert parse_config(BASE).physics.reduced_area == 0.99
    assert parse_config(PAPER).physics.capillary == pytest.approx(0.01, rel=1e-15)


# --------------------------------------------------------------------------------------------
# Files: TOML nan/inf, missing, malformed, not UTF-8
# --------------------------------------------------------------------------------------------
GOOD_TOML = """\
engine = "theory"
[physics]
reduced_area = 0.99
capillary = 0.01
[numerics]
t_end = 1.0
dt = 0.01
"""


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("reduced_area = 0.99", "reduced_area = nan", "physics.reduced_area"),
        ("capillary = 0.01", "capillary = inf", "physics.capillary"),
        ("t_end = 1.0", "t_end = -inf", "numerics.t_end"),
        ("dt = 0.01", "dt = +nan", "numerics.dt"),
    ],
)
def test_toml_non_finite_numbers(tmp_path: Path, old: str, new: str, field: str) -> None:
    path = tmp_path / "run.toml"
    path.write_text(GOOD_TOML.replace(old, new), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert_one_line(info.value, field, "finite number")


def test_load_good_file(tmp_path: Path) -> None:
    path = tmp_path / "run.toml"
    path.write_text(GOOD_TOML, encoding="utf-8")
    config = load_config(path)
    assert config.physics.reduced_area == 0.99 and config.numerics.dt == 0.01


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.field == str(path)
    assert_one_line(info.value, "absent.toml", "no such configuration file")
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_config(tmp_path)  # a directory is not a configuration file


def test_malformed_toml(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text(GOOD_TOML.replace("[numerics]", "[numerics"), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert_one_line(info.value, "broken.toml", "malformed TOML")
    assert "line 5" in str(info.value)  # says where


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(GOOD_TOML.replace('"theory"', '"th\u00e9ory"').encode("latin-1"))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert_one_line(info.value, "latin1.toml", "utf-8")


# --------------------------------------------------------------------------------------------
# The [paper] table
# --------------------------------------------------------------------------------------------
def test_paper_expansion() -> None:
    eps, q, c, kappa_bar, m = 0.02, 3.0, 1.5, 0.8, 3
    config = parse_config(
        {"paper": {"eps": eps, "Q": q, "C": c, "lambda": 2.5, "kappa_bar": kappa_bar, "M": m}}
    )
    assert config.physics.reduced_area == pytest.approx(1 - 1.5 * (eps * q) ** 2, rel=1e-15)
    assert config.physics.capillary == pytest.approx(eps * c, rel=1e-15)
    assert config.physics.viscosity_ratio == 2.5
    (mode,) = config.membrane.bending
    assert mode.mode == m and mode.phase == 0.0
    assert mode.amplitude == pytest.approx(eps * kappa_bar, rel=1e-15)
    assert config.membrane.spontaneous_curvature.modes == ()
    # eps = sqrt(2/3) sqrt(1 - R_A) / Q inverts the expansion.
    assert par.eps_from_reduced_area(config.physics.reduced_area, q) == pytest.approx(
        eps, rel=1e-12
    )


def test_paper_kappa_bar_over_c_route() -> None:
    eps, c, ratio = 0.01, 0.5, 1.6
    via_ratio = parse_config({"paper": {"eps": eps, "C": c, "kappa_bar_over_C": ratio}})
    via_kappa = parse_config({"paper": {"eps": eps, "C": c, "kappa_bar": ratio * c}})
    assert via_ratio == via_kappa
    amplitude = via_ratio.membrane.bending[0].amplitude
    assert amplitude == pytest.approx(eps * ratio * c, rel=1e-15)
    assert par.kappa_bar_over_c(amplitude, via_ratio.physics.capillary) == pytest.approx(
        ratio, rel=1e-14
    )


def test_paper_spontaneous_curvature_and_zero_kappa() -> None:
    config = parse_config(
        {"paper": {"eps": 0.01, "C": 1.0, "kappa_bar": 0.0, "zeta_bar": 2.0, "H0": 0.5}}
    )
    assert config.membrane.bending == ()
    sc = config.membrane.spontaneous_curvature
    assert sc.mean == 0.5
    assert sc.modes[0].mode == 2 and sc.modes[0].amplitude == pytest.approx(0.02, rel=1e-15)


def canonical_numbers(config: Config) -> dict[str, float]:
    return {
        "reduced_area": config.physics.reduced_area,
        "capillary": config.physics.capillary,
        "viscosity_ratio": config.physics.viscosity_ratio,
        "amplitude": config.membrane.bending[0].amplitude,
    }


def test_split_invariance_of_the_canonical_form() -> None:
    # Only eps*Q, eps*C and eps*kappa_bar matter: two splits give the same physical problem.
    one = parse_config({"paper": {"eps": 0.01, "Q": 3.0, "C": 1.0, "kappa_bar": 0.8}})
    two = parse_config({"paper": {"eps": 0.03, "Q": 1.0, "C": 1.0 / 3.0, "kappa_bar": 0.8 / 3}})
    a, b = canonical_numbers(one), canonical_numbers(two)
    for key in a:
        assert a[key] == pytest.approx(b[key], rel=1e-14, abs=0), key
    assert one.membrane.bending[0].mode == two.membrane.bending[0].mode == 2
    assert one.numerics == two.numerics and one.initial == two.initial


# --------------------------------------------------------------------------------------------
# Canonical TOML and replace
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "data",
    [
        BASE,
        PAPER,
        with_("numerics.modes", 8, with_("initial.shape", [{"mode": 3, "amplitude": 0.2}])),
        with_(
            "membrane.spontaneous_curvature",
            {"mean": 0.1, "modes": [{"mode": 2, "amplitude": 0.01, "phase": 0.3}]},
        ),
        with_("engine", "bim", with_("physics.flow", "poiseuille")),
    ],
    ids=["base", "paper", "shape_modes", "spontaneous", "bim"],
)
def test_to_toml_round_trip(data: dict[str, Any]) -> None:
    config = parse_config(data)
    text = config.to_toml()
    again = parse_config(tomllib.loads(text))
    assert again == config
    assert again.to_toml() == text  # canonical form is a fixed point
    assert "paper" not in tomllib.loads(text)


def test_replace_with_dotted_keys() -> None:
    config = parse_config(BASE)
    new = config.replace(
        {"physics.viscosity_ratio": 4.0, "numerics.points": 128, "initial.inclination": 0.1}
    )
    assert new.physics.viscosity_ratio == 4.0
    assert new.numerics.points == 128
    assert new.initial.inclination == 0.1
    assert new.physics.reduced_area == config.physics.reduced_area
    assert new.membrane == config.membrane
    assert config.physics.viscosity_ratio == 1.0  # the original is unchanged (frozen)
    assert new.replace({"physics.viscosity_ratio": 1.0}) == config.replace(
        {"numerics.points": 128, "initial.inclination": 0.1}
    )


def test_replace_paper_keys_of_a_paper_file() -> None:
    config = load_config(EXAMPLES / "fig3a_swinging.toml")  # gives [paper] only
    new = config.replace({"paper.kappa_bar_over_C": 1.2, "numerics.t_end": 1.0})
    # bending amplitude eps * kappa_bar = 0.01 * 1.2 (C = 1); the rest as expanded before
    assert new.membrane.bending[0].amplitude == pytest.approx(0.012, rel=1e-12)
    assert new.physics == config.physics
    assert new.numerics.t_end == 1.0
    assert new.replace({"paper.kappa_bar_over_C": 0.8, "numerics.t_end": config.numerics.t_end}
                       ) == config
    later = config.replace({"numerics.t_end": 1.0}).replace({"paper.M": 4})  # kept through
    assert later.membrane.bending[0].mode == 4 and later.numerics.t_end == 1.0
    with pytest.raises(ConfigError) as info:
        config.replace({"physics.capillary": 0.02}).replace({"paper.M": 4})
    assert_one_line(info.value, "paper.M", "no [paper] table")
    with pytest.raises(ConfigError) as info:
        parse_config(BASE).replace({"paper.M": 4})
    assert_one_line(info.value, "paper.M", "no [paper] table")


def test_replace_validates() -> None:
    config = parse_config(BASE)
    with pytest.raises(ConfigError) as info:
        config.replace({"physics.reduced_area": 1.5})
    assert_one_line(info.value, "physics.reduced_area", "less than or equal to 1")
    with pytest.raises(ConfigError) as info:
        config.replace({"numerics.dtt": 0.1})
    assert_one_line(info.value, "numerics.dtt", "unknown key")
    with pytest.raises(ConfigError) as info:
        config.replace({"engine": "theory", "physics.flow": "extensional"})
    assert_one_line(info.value, "physics.flow", "supports only 'shear'")


def test_config_is_frozen() -> None:
    config = parse_config(BASE)
    with pytest.raises(ValueError, match="frozen"):
        config.physics.capillary = 1.0  # type: ignore[misc]


def test_theory_modes_default_and_explicit() -> None:
    deep = with_("membrane.bending", [{"mode": 5, "amplitude": 0.01}])
    assert parse_config(deep).theory_modes == 7  # highest mode + 2
    assert parse_config(BASE).theory_modes == 6  # at least 6
    assert parse_config(with_("numerics.modes", 9, deep)).theory_modes == 9


def test_every_example_configuration_is_valid():
    from pathlib import Path

    from mcvesicle.config import load_config

    examples = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))
    assert len(examples) >= 10
    for path in examples:
        load_config(path)  # raises ConfigError with the file and field otherwise


def test_the_refinement_cap_defaults_to_512_points_or_n():
    """numerics.max_points: by default max(512, N); below N it is refused."""
    from mcvesicle.config import Numerics

    assert Numerics().points_limit == 512
    assert Numerics(points=1024).points_limit == 1024
    assert Numerics(max_points=64).points_limit == 64
    with pytest.raises(ValueError, match=r"max_points \(32\) must be at least points \(64\)"):
        Numerics(max_points=32)
