"""`noe export DIR --rrd --mcap`: a short flight exported and read back with each format's own
reader (mcap's with the protobuf decoder; rerun's RrdReader and `rerun rrd verify`), and bad
folders refused in one line."""

import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from noeflight.cli import app
from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly

SHORT = Path(__file__).parent / "data" / "scenarios" / "gym_short.toml"
runner = CliRunner()


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("short")
    result = fly(load_scenario(str(SHORT)))
    result.save(folder)
    out = runner.invoke(app, ["export", str(folder), "--rrd", "--mcap"])
    assert out.exit_code == 0, out.output
    return folder, result


def _mcap_messages(path):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {s.name for s in summary.schemas.values()}
        msgs = [(c.topic, m.log_time, p) for _, c, m, p in reader.iter_decoded_messages()]
    return schemas, msgs


def test_mcap_reads_back_with_foxglove_schemas_counts_and_increasing_times(exported):
    folder, result = exported
    schemas, msgs = _mcap_messages(folder / "flight.mcap")
    assert schemas == {
        "foxglove.FrameTransform", "foxglove.PoseInFrame", "foxglove.SceneUpdate",
        "foxglove.RawImage", "foxglove.CameraCalibration", "foxglove.Grid", "foxglove.Log",
    }  # fmt: skip
    counts = Counter(topic for topic, _, _ in msgs)
    rows = result.log.num_rows
    t_end = float(result.summary["flight_time_s"])
    frames = int(np.floor(t_end * 10.0 + 1e-9)) + 1  # every sensor tick from t = 0 ...
    assert counts["/tf"] == rows + 3  # the helicopter's every row + 3 fixed frames
    assert counts["/helicopter/pose"] == rows
    assert counts["/sensor/range"] == counts["/sensor/calibration"] == -(-frames // 5)
    assert counts["/database/height"] == int(np.floor(t_end / 2.0 + 1e-9)) + 1
    assert counts["/events"] == len(result.events)
    assert counts["/scene/world"] == counts["/scene/helicopter"] == 1
    last: dict[str, int] = {}
    for topic, t_ns, _ in msgs:
        assert t_ns >= last.get(topic, -1)
        last[topic] = t_ns
    assert last["/helicopter/pose"] == round(float(result.column("t_s")[-1]) * 1e9)
    img = next(p for topic, _, p in msgs if topic == "/sensor/range")
    depth = np.frombuffer(img.data, dtype="<f4").reshape(img.height, img.width)
    assert (img.width, img.height, img.encoding) == (128, 128, "32FC1")
    # level flight over flat ground: the lower rows see the ground, at most 250 m away
    assert np.all(depth[-1] > 0.0) and depth.max() <= 250.0
    grid = next(p for topic, _, p in msgs if topic == "/database/height")
    assert grid.column_count == 350 and len(grid.data) == 350 * 350 * 8
    pose = [p for topic, _, p in msgs if topic == "/helicopter/pose"]
    assert pose[-1].pose.position.x == pytest.approx(float(result.column("north_m")[-1]))
    assert pose[-1].pose.position.z == pytest.approx(-float(result.column("h_m")[-1]))


def test_rrd_loads_with_rerun_and_verifies(exported):
    from rerun.chunk import RrdReader

    folder, result = exported
    rows = Counter()
    for chunk in RrdReader(folder / "flight.rrd").stream():
        rows[chunk.entity_path] += chunk.num_rows
    assert rows["/world/helicopter"] == result.log.num_rows
    assert rows["/world/terrain"] == rows["/world/helicopter/sensor"] == 1
    t_end = float(result.summary["flight_time_s"])
    frames = int(np.floor(t_end * 10.0 + 1e-9)) + 1
    assert rows["/world/helicopter/sensor/range"] == -(-frames // 5) + 1  # + the pinhole
    assert rows["/database/height"] == rows["/database/seen"] == int(t_end // 2.0) + 1
    assert rows["/events"] == len(result.events)
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent))
    if rerun is not None:  # rerun-sdk's own command: every chunk against its schema
        done = subprocess.run([rerun, "rrd", "verify", str(folder / "flight.rrd")],
                              capture_output=True, text=True, timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr[-500:]


def test_no_sensor_exports_without_flying_again(exported, tmp_path):
    folder, result = exported
    out = runner.invoke(
        app, ["export", str(folder), "--mcap", "--no-sensor", "--out", str(tmp_path)]
    )
    assert out.exit_code == 0, out.output
    _, msgs = _mcap_messages(tmp_path / "flight.mcap")
    counts = Counter(topic for topic, _, _ in msgs)
    assert counts["/sensor/range"] == 0 and counts["/helicopter/pose"] == result.log.num_rows


def _refused(args):
    out = runner.invoke(app, ["export", *args])
    assert out.exit_code == 2, out.output
    lines = [ln for ln in out.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in out.output
    return lines[0]


def test_bad_folders_are_refused_in_one_line_naming_the_file(exported, tmp_path):
    folder, _ = exported
    assert "summary.json" in _refused([str(tmp_path), "--mcap"])
    assert "not a folder" in _refused([str(tmp_path / "nowhere"), "--rrd"])
    assert "--rrd, --mcap" in _refused([str(folder)])
    broken = tmp_path / "broken"
    shutil.copytree(folder, broken)
    (broken / "log.parquet").write_bytes(b"not parquet")
    assert "log.parquet" in _refused([str(broken), "--mcap"])
    # another flight's scenario: the flight flown again is not the saved one
    other = tmp_path / "other"
    shutil.copytree(folder, other)
    text = (other / "scenario.toml").read_text()
    (other / "scenario.toml").write_text(text.replace("seed = 3", "seed = 4"))
    line = _refused([str(other), "--mcap"])
    assert "log.parquet" in line and "not this one" in line
