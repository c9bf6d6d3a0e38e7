"""Gait speeds measured from clips: synthetic takes of known speed, the table, old databases."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from motiondb.gait_speeds import LOCOMOTION_CONTENTS, METHOD, gait_speed_table, measure_clip, window_speeds
from services.scheduler.domain.vocabulary import LOCOMOTION_ACTIONS

FPS = 30.0


def take(speed: float, seconds: float, ramp_s: float = 0.0, heading_deg: float = 30.0,
         sway_m: float = 0.03) -> np.ndarray:
    """(T, 2) hip ground track: from rest, speed rising linearly over `ramp_s`, then steady,
    with a lateral sway of one side per step (about 0.55 s) as a walking hip has."""
    t = np.arange(int(round(seconds * FPS)) + 1) / FPS
    v = speed * np.clip(t / ramp_s, 0.0, 1.0) if ramp_s > 0 else np.full_like(t, speed)
    s = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2) / FPS])
    side = sway_m * np.sin(np.pi * t / 0.55)
    a = np.radians(heading_deg)
    forward, left = np.array([np.sin(a), np.cos(a)]), np.array([np.cos(a), -np.sin(a)])
    return s[:, None] * forward + side[:, None] * left


def test_window_speed_of_a_steady_take_is_its_speed_everywhere():
    speed = window_speeds(take(1.5, 4.0, sway_m=0.0), FPS)
    assert speed.shape == (121,) and np.allclose(speed, 1.5, atol=1e-9)  # ends included
    with pytest.raises(ValueError, match=r"\(T, 2\)"):
        window_speeds(np.zeros((10, 3)), FPS)


@pytest.mark.parametrize("speed", [0.7, 1.3, 2.8, 3.6])
def test_steady_speed_and_run_up_of_a_take_from_rest(speed):
    gait = measure_clip(take(speed, 5.0, ramp_s=1.0), FPS)
    assert gait is not None
    assert gait.steady_mps == pytest.approx(speed, rel=0.01)  # the sway costs < 1 %
    # 90 % of a linear 1 s ramp: at 0.9 s, after 0.5 * 0.9 s * 0.9 v
    assert gait.accel_s == pytest.approx(0.9, abs=2 / FPS)
    assert gait.accel_m == pytest.approx(0.405 * speed, rel=0.08)


def test_a_take_already_moving_needs_no_run_up_and_a_short_one_is_not_measured():
    gait = measure_clip(take(2.0, 3.0), FPS)
    assert gait is not None and gait.accel_s == 0.0 and gait.accel_m == 0.0
    assert measure_clip(take(3.0, 0.6), FPS) is None  # shorter than 1 s + one window
    assert measure_clip(np.zeros((90, 2)), FPS) is None  # never moves


def test_table_rows_per_content_and_style():
    tracks = [("walk", "happy", take(1.4, 4.0)), ("walk", "happy", take(1.6, 4.0)),
              ("walk", "old", take(0.7, 4.0)), ("run", "elderly", take(2.5, 3.0, ramp_s=1.0)),
              ("bow", "normal", take(0.0, 3.0)), ("dash", "normal", take(4.0, 0.5))]
    clips, start = [], 0
    for content, style, track in tracks:
        clips.append({"content": content, "style": style, "start": start, "nframes": len(track)})
        start += len(track)
    roots = np.concatenate([np.stack([t[:, 0], np.ones(len(t)), t[:, 1]], axis=1) for *_, t in tracks])
    table = gait_speed_table(clips, roots.astype(np.float32), FPS)
    assert table["method"] == METHOD
    rows = {(r["content"], r["style"]): r for r in table["rows"]}
    assert set(rows) == {("walk", None), ("walk", "happy"), ("walk", "old"), ("run", None), ("run", "elderly")}
    assert rows[("walk", "happy")]["steady_mps"] == pytest.approx(1.5, rel=0.01)
    assert rows[("walk", "happy")]["clips"] == 2
    walk = rows[("walk", None)]
    assert walk["clips"] == 3 and walk["steady_mps"] == pytest.approx(1.4, rel=0.01)
    assert walk["min_mps"] == pytest.approx(0.7, rel=0.01) and walk["max_mps"] == pytest.approx(1.6, rel=0.01)
    assert rows[("run", "elderly")]["accel_s"] == pytest.approx(0.9, abs=2 / FPS)
    assert [r["style"] for r in table["rows"]][:1] == [None]  # the content row leads
    json.dumps(table)  # it goes into meta.json as it is


def test_locomotion_contents_are_the_schedulers():
    assert LOCOMOTION_CONTENTS == LOCOMOTION_ACTIONS


def test_an_old_database_is_measured_on_open_and_db_info_shows_it(motion_db):
    table = motion_db.gait_speeds  # this database may predate the table: measured on open
    assert table["method"] == METHOD
    rows = {(r["content"], r["style"]): r for r in table["rows"]}
    walk, run, dash = (rows[(g, None)]["steady_mps"] for g in ("walk", "run", "dash"))
    assert 0.9 < walk < 1.6 < 2.0 < run < dash < 5.0
    assert {c for c, _ in rows} <= set(LOCOMOTION_CONTENTS)

    from storymotion.cli import build_cli

    result = CliRunner().invoke(build_cli(), ["db", "info", "--db", str(motion_db.path), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["gait_speeds"]["rows"] == table["rows"]


def test_step_length_from_alternate_foot_strikes():
    from motiondb.gait_speeds import foot_strikes, step_lengths

    fps, n = 30.0, 150
    ground = np.stack([np.zeros(n), np.arange(n) / fps * 1.2], axis=1)  # 1.2 m/s along +Z
    contacts = np.zeros((n, 4), dtype=np.float32)
    for k, first in enumerate(range(5, n - 10, 15)):  # a strike every 0.5 s, feet alternating
        cols = (0, 1) if k % 2 == 0 else (2, 3)
        contacts[first : first + 12, cols[k % 2 == 1]] = 1.0
    frames, feet = foot_strikes(contacts)
    assert list(feet[:4]) == [0, 1, 0, 1] and list(frames[:3]) == [5, 20, 35]
    assert step_lengths(ground, frames, feet) == pytest.approx(0.6)  # 1.2 m/s x 0.5 s
    table = gait_speed_table([{"content": "walk", "style": "normal", "start": 0, "nframes": n}],
                             np.concatenate([ground[:, :1], np.ones((n, 1)), ground[:, 1:]], axis=1), fps, contacts)
    assert table["rows"][0]["step_m"] == pytest.approx(0.6)
    with pytest.raises(ValueError):
        foot_strikes(np.zeros((5, 3)))


def _walk_database(mocap_dir, tmp_path):
    """A database built from three Bandai walks (cfg and data as the dataset lays them out)."""
    import shutil

    from motiondb.build import build_database
    from motiondb.sources import list_sources

    src = tmp_path / "bandai-1"
    shutil.copytree(mocap_dir / "bandai-1" / "cfg", src / "cfg")
    (src / "data").mkdir()
    for stem in ("dataset-1_walk_normal_001", "dataset-1_walk_normal_002", "dataset-1_walk_happy_001"):
        for suffix in (".bvh", ".json"):
            shutil.copy(mocap_dir / "bandai-1" / "data" / f"{stem}{suffix}", src / "data")
    build_database(list_sources(tmp_path, tmp_path / "cache"), tmp_path / "db", workers=1)
    return tmp_path / "db"


def test_the_build_stores_step_lengths_and_an_older_database_gets_them_on_open(mocap_dir, tmp_path, monkeypatch):
    import motiondb.database as database
    from motiondb import open_database
    from motiondb.gait_speeds import SPEEDS_V1

    path = _walk_database(mocap_dir, tmp_path)
    stored = json.loads((path / "meta.json").read_text())["gait_speeds"]
    assert stored["method"] == METHOD
    walk = {r["style"]: r for r in stored["rows"] if r["content"] == "walk"}
    assert set(walk) == {None, "normal", "happy"} and all(0.4 < r["step_m"] < 1.0 for r in walk.values())

    def measured(*args, **kwargs):
        raise AssertionError("a table the build stored is not measured again on open")

    with monkeypatch.context() as m:  # a current database: the stored table, as stored
        m.setattr(database, "gait_speed_table", measured)
        m.setattr(database, "with_step_lengths", measured)
        assert open_database(path).gait_speeds == stored

    # a database whose table predates the step lengths (v1): the same speeds, the step lengths added
    meta = json.loads((path / "meta.json").read_text())
    meta["gait_speeds"] = {**stored, "method": SPEEDS_V1,
                           "rows": [{k: v for k, v in r.items() if k != "step_m"} for r in stored["rows"]]}
    (path / "meta.json").write_text(json.dumps(meta))
    with monkeypatch.context() as m:
        m.setattr(database, "gait_speed_table", measured)  # only the step lengths are computed
        assert open_database(path).gait_speeds == stored
