"""``liftsim run`` keeps DDS discovery on this host unless told otherwise (issue 11.7)."""

from __future__ import annotations

import os

import pytest

from liftsim_ros import cli
from liftsim_ros.commands import run as run_cmd

VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"


@pytest.mark.parametrize(
    ("argv", "env_before", "expected"),
    [
        ([], None, "LOCALHOST"),  # the default
        ([], "SUBNET", "LOCALHOST"),  # an inherited wide setting does not open it silently
        (["--discovery", "subnet"], None, "SUBNET"),  # the flag opens it
        (["--discovery", "env"], "SUBNET", "SUBNET"),  # or defers to the environment
        (["--discovery", "env"], None, None),
    ],
)
def test_discovery_range(
    argv: list[str], env_before: str | None, expected: str | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    if env_before is None:
        monkeypatch.delenv(VAR, raising=False)
    else:
        monkeypatch.setenv(VAR, env_before)
    args = cli.build_parser().parse_args(["run", *argv])
    shown = run_cmd.apply_discovery(args.discovery)
    assert os.environ.get(VAR) == expected
    assert shown == (expected or "(rmw default)")


def test_bad_discovery_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "--discovery", "internet"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.startswith("liftsim run: error: argument --discovery: invalid choice")
