"""CLI and config hygiene (issue 11.5): bounded, typed arguments; strict YAML; plausibility bounds.

Every bad argument is an argparse error: exit status 2, one line on stderr, no traceback,
and it happens before any work (so nothing can hang on a huge value). Bad config files
are a ConfigError naming the file, the line (or the dotted field) and the rule.
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import pytest

from liftsim_ros import cli
from liftsim_ros.commands import argtypes
from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.config import PLAUSIBLE, default_case_path, load_case, read_yaml

# the reproducers of issue 11, plus their neighbours in the other commands
BAD_ARGUMENTS = [
    (["frequencies", "--modes", "500"], "--modes"),
    (["frequencies", "--heights", "0"], "--heights"),
    (["frequencies", "--heights", "-5"], "--heights"),
    (["frequencies", "--heights", "100000000"], "--heights"),  # used to run for hours
    (["frequencies", "--heights", "12.5"], "--heights"),
    (["frequencies", "--speed", "nan"], "--speed"),
    (["frequencies", "--speed", "1e9"], "--speed"),
    (["frequencies", "--speed", "inf"], "--speed"),
    (["frequencies", "--band", "-1"], "--band"),  # used to report every floor clear
    (["frequencies", "--band", "0"], "--band"),
    (["frequencies", "/no/such/case.yaml"], "config"),
    (["simulate", "--out", "/proc/x"], "--out"),
    (["simulate", "--rate", "1e9"], "--rate"),  # used to hang
    (["simulate", "--rate", "0"], "--rate"),
    (["simulate", "--duration", "-3"], "--duration"),
    (["simulate", "--duration", "1e12"], "--duration"),
    (["simulate", "--modes", "0"], "--modes"),
    (["simulate", "--speed", "nan"], "--speed"),
    (["simulate", "--speed", "1e-9"], "--speed"),  # a vertical trip of years
    (["simulate", "--jerk", "0"], "--jerk"),
    (["resim", "/no/such/bag"], "bag"),
    (["resim", ".", "--rate", "-1"], "--rate"),
    (["run", "--trips", "abc"], "--trips"),
    (["run", "--trips", "1,nan"], "--trips"),
    (["run", "--duration", "-1"], "--duration"),
    (["run", "--domain-id", "999"], "--domain-id"),
    (["run", "--sway-source", "bogus"], "--sway-source"),
    (["run", "--status-every", "0"], "--status-every"),
    (["demo", "--speed", "0.01"], "--speed"),
    (["demo", "--domain", "x"], "--domain"),
    (["replay", ".", "--rate", "0"], "--rate"),
    (["replay", ".", "--clock", "-5"], "--clock"),
    (["replay", ".", "--topics", "drive/state"], "--topics"),  # not fully qualified
    (["replay", ".", "--topics", "/a//b"], "--topics"),
    (["report", ".", "--out", "/proc/x"], "--out"),
    (["run", "--params-dir", "/no/such/dir"], "--params-dir"),
    (["bench", "--modes", "2,x"], "--modes"),
    (["bench", "--duration", "nan"], "--duration"),
]


@pytest.mark.parametrize(("argv", "arg"), BAD_ARGUMENTS, ids=[" ".join(a) for a, _ in BAD_ARGUMENTS])
def test_bad_argument_is_one_line_exit_2(argv: list[str], arg: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("\n") == 1, err  # one line
    assert err.startswith(f"liftsim {argv[0]}: error: argument {arg}") or (
        arg in ("config", "bag") and "no such file" in err
    ), err


def test_bounded_float_rules() -> None:
    t = argtypes.bounded_float(0.0, 25.0, lo_open=True, unit="m/s")
    assert t("25") == 25.0 and t("1e-3") == 1e-3
    for bad in ("0", "25.0001", "nan", "-inf", "inf", "abc", ""):
        with pytest.raises(argparse.ArgumentTypeError, match=r"\(0, 25\] m/s"):
            t(bad)


def test_bounded_int_rules() -> None:
    t = argtypes.bounded_int(1, 32)
    assert t("32") == 32 and t(" 7 ") == 7
    for bad in ("0", "33", "1.0", "1e3", "x", "1" + "0" * 400):
        with pytest.raises(argparse.ArgumentTypeError, match=r"\[1, 32\]"):
            t(bad)


def test_float_list_rules() -> None:
    t = argtypes.float_list(0.0, 100.0, unit="m", max_items=3)
    assert t("10, 0,") == [10.0, 0.0]
    for bad in ("", ",", "1,2,3,4", "1,abc", "1,1e9", "nan"):
        with pytest.raises(argparse.ArgumentTypeError):
            t(bad)


def test_topic_and_dir_rules(tmp_path: Path) -> None:
    assert argtypes.topic_name("/drive/state") == "/drive/state"
    for bad in ("", "/", "drive", "/a/", "/a//b", "/1a", "/a b", "/" + "a" * 300):
        with pytest.raises(argparse.ArgumentTypeError):
            argtypes.topic_name(bad)
    assert argtypes.output_dir(str(tmp_path)) == str(tmp_path)
    assert argtypes.output_dir(str(tmp_path / "new" / "dir")) == str(tmp_path / "new" / "dir")
    (tmp_path / "f").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="not a directory"):
        argtypes.output_dir(str(tmp_path / "f"))
    assert argtypes.existing_dir(str(tmp_path)) == str(tmp_path)
    with pytest.raises(argparse.ArgumentTypeError, match="no such directory"):
        argtypes.existing_dir(str(tmp_path / "f"))


def test_new_path_rules(tmp_path: Path) -> None:
    assert argtypes.new_path(str(tmp_path / "a" / "b")) == str(tmp_path / "a" / "b")
    with pytest.raises(argparse.ArgumentTypeError, match="already exists"):
        argtypes.new_path(str(tmp_path))
    (tmp_path / "f").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="not a directory"):
        argtypes.new_path(str(tmp_path / "f" / "bag"))
    with pytest.raises(argparse.ArgumentTypeError, match="not writable"):
        argtypes.new_path("/proc/x")


# -- YAML -------------------------------------------------------------------------------------


def _case_text() -> str:
    return default_case_path().read_text(encoding="utf-8")


def _line_of(text: str, needle: str, nth: int = 1) -> int:
    """1-based line of the nth line containing ``needle``."""
    hits = [i + 1 for i, line in enumerate(text.splitlines()) if needle in line]
    return hits[nth - 1]


def test_good_case_still_loads(tmp_path: Path) -> None:
    f = tmp_path / "good.yaml"
    f.write_text(_case_text(), encoding="utf-8")
    assert load_case(f).installation.car_kg > 0  # type: ignore[union-attr]


def test_non_utf8_yaml_names_file_line_rule(tmp_path: Path) -> None:
    text = _case_text()
    lines = text.splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if "car_kg" in line)
    lines[k] = lines[k].rstrip("\n") + "  # caf\u00e9\n"
    f = tmp_path / "latin1.yaml"
    f.write_bytes("".join(lines).encode("latin-1"))
    with pytest.raises(ConfigError, match=rf"latin1\.yaml: line {k + 1} = .*not UTF-8 text \(byte 0xe9"):
        load_case(f)


@pytest.mark.parametrize("blob", [b"\x00\x01\x02MCAP\xff\xfe" * 20, b"kind: lift\n\x00\x07\n"])
def test_binary_yaml_is_rejected(tmp_path: Path, blob: bytes) -> None:
    f = tmp_path / "blob.yaml"
    f.write_bytes(blob)
    line = blob.count(b"\n", 0, blob.index(b"\x00")) + 1
    with pytest.raises(ConfigError, match=rf"blob\.yaml: line {line} = 'NUL byte': binary content"):
        read_yaml(f)


def test_control_character_is_rejected(tmp_path: Path) -> None:
    f = tmp_path / "ctl.yaml"
    f.write_text("kind: lift\nname: a\x07b\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"ctl\.yaml: line 2 = 'U\+0007': binary content: control character"):
        read_yaml(f)


def test_duplicate_key_names_both_lines(tmp_path: Path) -> None:
    text = _case_text()
    first = _line_of(text, "car_kg:")
    lines = text.splitlines(keepends=True)
    indent = lines[first - 1][: len(lines[first - 1]) - len(lines[first - 1].lstrip())]
    lines.insert(first, f"{indent}car_kg: 86.0\n")
    f = tmp_path / "dup.yaml"
    f.write_text("".join(lines), encoding="utf-8")
    with pytest.raises(
        ConfigError, match=rf"dup\.yaml: line {first + 1} = 'car_kg': duplicate key \(first given at line {first}\)"
    ):
        load_case(f)


def test_duplicate_key_in_flow_mapping(tmp_path: Path) -> None:
    f = tmp_path / "dup2.yaml"
    f.write_text("a: 1\nb: {x: 1, x: 2}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"line 2 = 'x': duplicate key"):
        read_yaml(f)


def test_merge_keys_are_not_duplicates(tmp_path: Path) -> None:
    f = tmp_path / "merge.yaml"
    f.write_text("base: &b {x: 1, y: 2}\nuse:\n  <<: *b\n  x: 3\n", encoding="utf-8")
    assert read_yaml(f)["use"] == {"x": 3, "y": 2}


def test_syntax_error_has_line(tmp_path: Path) -> None:
    f = tmp_path / "syntax.yaml"
    f.write_text("kind: lift\ninstallation:\n  a: [1, 2\n  b: 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"syntax\.yaml: line \d+ = .*not valid YAML"):
        read_yaml(f)


def test_huge_integer_is_a_named_error(tmp_path: Path) -> None:
    text = _case_text()
    line = _line_of(text, "car_kg:")
    f = tmp_path / "zeros.yaml"
    f.write_text(text.replace("car_kg: 8600.0", "car_kg: 1" + "0" * 400, 1), encoding="utf-8")
    assert "1" + "0" * 400 in f.read_text()
    with pytest.raises(ConfigError, match=r"installation\.masses\.car_kg = .*out of range"):
        load_case(f)
    g = tmp_path / "zeros5000.yaml"
    g.write_text(text.replace("car_kg: 8600.0", "car_kg: 1" + "0" * 5000, 1), encoding="utf-8")
    with pytest.raises(ConfigError, match=rf"zeros5000\.yaml: line {line} = .*integer too long"):
        load_case(g)


def test_oversized_file_is_rejected(tmp_path: Path) -> None:
    f = tmp_path / "big.yaml"
    f.write_bytes(b"# padding\n" * 200)
    with pytest.raises(ConfigError, match=r"too large for a config file \(at most 1000\)"):
        read_yaml(f, max_bytes=1000)


@pytest.mark.parametrize(
    ("old", "key", "bound"),
    [
        ("car_kg: 8600.0", "installation.masses.car_kg", "car_kg"),
        ("counterweight_kg: 7800.0", "installation.masses.counterweight_kg", "counterweight_kg"),
        ("comp_sheave_kg: 8000.0", "installation.masses.comp_sheave_kg", "comp_sheave_kg"),
        ("axial_stiffness_n: 95276193", "installation.suspension_ropes.axial_stiffness_n", "axial_stiffness_n"),
        ("in_plane_stiffness_n_m: 80000.0", "installation.guides.in_plane_stiffness_n_m", "stiffness_n_m"),
        ("amplitude_m: 0.90", "scenario.sway.in_plane.amplitude_m", "amplitude_m"),
    ],
)
def test_plausibility_bounds(tmp_path: Path, old: str, key: str, bound: str) -> None:
    text = _case_text()
    assert old in text
    value = PLAUSIBLE[bound] * 1.5
    f = tmp_path / "implausible.yaml"
    f.write_text(text.replace(old, f"{old.split(':')[0]}: {value!r}", 1), encoding="utf-8")
    rule = f"{key} = {value!r}: implausible: must be <= {PLAUSIBLE[bound]:g}"
    with pytest.raises(ConfigError, match=re.escape(rule)):
        load_case(f)
    at_bound = tmp_path / "at_bound.yaml"  # the bound itself is allowed
    at_bound.write_text(text.replace(old, f"{old.split(':')[0]}: {float(PLAUSIBLE[bound])!r}", 1), encoding="utf-8")
    try:
        load_case(at_bound)
    except ConfigError as exc:  # another rule (geometry, ...) may object, never the plausibility bound
        assert "implausible" not in str(exc)


@pytest.mark.parametrize("name", ["latin1", "dup", "zeros"])
def test_bad_yaml_through_the_cli_is_one_line(
    tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    text = _case_text()
    f = tmp_path / f"{name}.yaml"
    if name == "latin1":
        f.write_bytes(text.replace("# M1", "# caf\u00e9 M1").encode("latin-1"))
    elif name == "dup":
        f.write_text(text.replace("car_kg: 8600.0", "car_kg: 8600.0\n    car_kg: 1.0"), encoding="utf-8")
    else:
        f.write_text(text.replace("car_kg: 8600.0", "car_kg: 1" + "0" * 400), encoding="utf-8")
    for command in ("frequencies", "simulate"):
        extra = ["--plot", ""] if command == "frequencies" else ["--out", str(tmp_path / f"out-{command}")]
        assert cli.main([command, str(f), *extra]) == 1
        err = capsys.readouterr().err
        assert "Traceback" not in err and err.count("\n") == 1, err
        assert err.startswith(f"liftsim {command}: error: {f}"), err
        assert not (tmp_path / f"out-{command}").exists()


def test_frames_cap_stops_a_run_of_hours_before_it_starts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from liftsim_ros.commands.simulate import MAX_FRAMES

    out = tmp_path / "long"
    assert cli.main(["simulate", "--duration", "3600", "--rate", "2000", "--quiet", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"{3600 * 2000:.3g} frames; at most {MAX_FRAMES:g} per run" in err
    assert not out.exists()


def test_parsed_values_are_finite() -> None:
    args = cli.build_parser().parse_args(["frequencies", "--speed", "3.5", "--heights", "20", "--band", "2"])
    assert (args.speed, args.heights, args.band) == (3.5, 20, 2.0)
    assert all(math.isfinite(v) for v in (args.speed, args.band))
    run_args = cli.build_parser().parse_args(["run", "--trips", "236,0"])
    assert run_args.trips == [236.0, 0.0]


def test_bag_warnings_are_one_line(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    import warnings

    from liftsim_ros.io.mcap_file import BagRecoveryWarning

    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)  # restored after the test
    cli._one_line_warnings("report")
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.warn("x.mcap: chunk at byte offset 12 is damaged", BagRecoveryWarning, stacklevel=1)
    assert capsys.readouterr().err == "liftsim report: warning: x.mcap: chunk at byte offset 12 is damaged\n"


def test_case_text_with_a_relative_vertical_config_resolves_against_its_source() -> None:
    """A bag's stored case text (TF frames of simulate's bag) keeps the case file's relative paths."""
    from liftsim_ros.batch.bagio import frames_of_case_yaml

    case = Path(__file__).resolve().parents[1] / "config" / "midrise_2to1.yaml"
    text = case.read_text(encoding="utf-8")
    assert "vertical_config: vertical_2to1.yaml" in text
    assert frames_of_case_yaml(text, str(case)) is not None
    # without its source the file cannot be found: the bag gets no /tf, with a warning naming it
    with pytest.warns(UserWarning, match=r"no /tf in this bag.*vertical_2to1\.yaml"):
        assert frames_of_case_yaml(text) is None
