"""Config errors name the file, the key path and the reason, and the CLI shows no traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from cell.cli import main
from cell.config import load_config
from core.errors import ConfigError
from tests.conftest import UR5_SIM


def write_variant(tmp_path: Path, edit: dict, drop: tuple[str, ...] = ()) -> Path:
    """A copy of ur5_sim.yaml with nested keys replaced (``{"camera.noise.enabled": x}``)."""
    data = yaml.safe_load(UR5_SIM.read_text())
    for dotted, value in edit.items():
        *parents, leaf = dotted.split(".")
        node = data
        for key in parents:
            node = node[key]
        node[leaf] = value
    for dotted in drop:
        *parents, leaf = dotted.split(".")
        node = data
        for key in parents:
            node = node[key]
        del node[leaf]
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_default_config_is_valid() -> None:
    config = load_config(UR5_SIM)
    assert config.cell_id == "ur5-sim"
    assert set(config.drivers) == {"world", "camera", "arm", "gripper"}
    assert config.resolved()["camera"]["noise"]["axial_base_m"] == pytest.approx(0.0012)


def test_misspelled_nested_key_names_file_key_and_suggestion(tmp_path: Path) -> None:
    data = yaml.safe_load(UR5_SIM.read_text())
    data["camera"]["noise"]["dropout_rat"] = data["camera"]["noise"].pop("dropout_rate")
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.file == path
    assert info.value.key == "camera.noise.dropout_rat"
    assert str(info.value).startswith(
        f"{path}: camera.noise.dropout_rat: unknown key; did you mean 'dropout_rate'?"
    )


def test_misspelled_top_level_key(tmp_path: Path) -> None:
    path = write_variant(tmp_path, {"cel_id": "x"}, drop=("cell_id",))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.key == "cel_id"
    assert info.value.reason.startswith("unknown key; did you mean 'cell_id'?")


def test_wrong_type_names_key_and_value(tmp_path: Path) -> None:
    path = write_variant(tmp_path, {"camera.horizontal_fov_deg": "wide"})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.key == "camera.horizontal_fov_deg"
    assert "valid number" in info.value.reason and "'wide'" in info.value.reason


def test_out_of_range_value_is_refused(tmp_path: Path) -> None:
    path = write_variant(tmp_path, {"camera.noise.dropout_rate": 1.5})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.key == "camera.noise.dropout_rate"
    assert "less than or equal to 1" in info.value.reason


def test_list_index_appears_in_key_path(tmp_path: Path) -> None:
    path = write_variant(tmp_path, {"layout.pick_bin.center": [0.4, "left"]})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.key == "layout.pick_bin.center[1]"


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"{path}: config file not found"


def test_invalid_yaml_gives_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("cell_id: a\ncamera: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert "invalid YAML: line" in info.value.reason


def test_unknown_driver_lists_known_ones(tmp_path: Path) -> None:
    path = write_variant(tmp_path, {"camera.driver": "sim_kinnect"})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.key == "camera.driver"
    assert info.value.reason.startswith("unknown driver 'sim_kinnect'; known camera drivers:")
    assert "sim_kinect" in info.value.reason


def test_driver_of_wrong_kind_is_refused(tmp_path: Path) -> None:
    path = write_variant(tmp_path, {"camera.driver": "sim_world"})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.reason == "driver 'sim_world' is a world driver, not a camera"


def test_cli_check_ok_prints_resolved_config(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(UR5_SIM)]) == 0
    out = yaml.safe_load(capsys.readouterr().out)
    assert out["camera"]["driver"] == "sim_kinect"
    assert out["world"]["scene"]["objects"] == 8


def test_cli_check_bad_key_exits_nonzero_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = yaml.safe_load(UR5_SIM.read_text())
    data["camera"]["widht"] = 640
    path = tmp_path / "typo.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        f"error: {path}: camera.widht: unknown key; did you mean 'width'? "
        "(allowed: calibration_error, far_m, height, horizontal_fov_deg, near_m, noise, pose, seed, width)"
    ]
    assert "Traceback" not in err


def test_a_fleet_client_listens_on_nothing_and_needs_its_router(tmp_path: Path) -> None:
    client = load_config(
        write_variant(tmp_path, {"bus": {"mode": "client", "connect": ["tcp/127.0.0.1:7447"]}})
    )
    assert client.bus.listen == () and client.bus.connect == ("tcp/127.0.0.1:7447",)
    for bus, reason in (
        (
            {"mode": "client", "connect": ["tcp/127.0.0.1:7447"], "listen": ["tcp/127.0.0.1:7448"]},
            "listens on nothing",
        ),
        ({"mode": "client"}, "needs bus.connect"),
    ):
        with pytest.raises(ConfigError) as info:
            load_config(write_variant(tmp_path, {"bus": bus}))
        assert info.value.key == "bus" and reason in str(info.value)


def test_run_as_a_fleet_member_renames_the_cell_and_makes_it_a_client() -> None:
    member = load_config(UR5_SIM).as_fleet_member("cell-7", ("tcp/127.0.0.1:7447",))
    assert member.cell_id == "cell-7"
    assert (member.bus.mode, member.bus.listen, member.bus.connect) == ("client", (), ("tcp/127.0.0.1:7447",))
    assert member.bus.metrics_period_s == load_config(UR5_SIM).bus.metrics_period_s


def test_a_fleet_member_needs_its_own_keys_and_a_bus(tmp_path: Path) -> None:
    fixed = load_config(write_variant(tmp_path, {"bus": {"prefix": "site/cell"}}))
    with pytest.raises(ConfigError) as info:
        fixed.as_fleet_member("cell-7", None)
    assert info.value.key == "bus.prefix"
    quiet = load_config(write_variant(tmp_path, {"bus": {"enabled": False}}))
    assert quiet.as_fleet_member(None, ("tcp/127.0.0.1:7447",)).bus.enabled  # --connect joins


@pytest.mark.parametrize(
    "args", [["--cell-id", "cell 7"], ["--connect", "127.0.0.1:7447"], ["--cell-id", "a/b"]]
)
def test_a_bad_fleet_flag_is_one_usage_line(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["run", str(UR5_SIM), *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "error: argument" in err and "Traceback" not in err
