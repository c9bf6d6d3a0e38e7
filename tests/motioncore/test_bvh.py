"""BVH reading and writing: exact round trips on the real mocap, an independent reader, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.bvh import BvhError, bvh_to_motion, motion_to_bvh, read_bvh, write_bvh
from motioncore.skeleton import motion_positions

SMALL = """HIERARCHY
ROOT hip
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  JOINT knee
  {
    OFFSET 0 -40 0
    CHANNELS 3 Xrotation Zrotation Yrotation
    End Site
    {
      OFFSET 0 -40 0
    }
  }
  JOINT arm
  {
    OFFSET 99 99 99
    CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
    JOINT hand
    {
      OFFSET 20 0 0
      CHANNELS 1 Zrotation
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0166667
1 90 2 10 0 0 45 0 0 10 20 0 0 0 90 30
1.5 90 2 20 0 0 45 0 0 10 20 0 0 0 90 30
2 90 2 30 0 0 45 0 0 10 25 0 0 0 90 30
"""


def test_every_bandai1_file_round_trips_exactly(bandai1_files):
    assert len(bandai1_files) == 174
    for path in bandai1_files:
        first = read_bvh(path)
        second = read_bvh(write_bvh(first))
        assert [j.name for j in second.joints] == [j.name for j in first.joints]
        assert [j.channels for j in second.joints] == [j.channels for j in first.joints]
        assert second.frame_time == pytest.approx(first.frame_time, abs=1e-9)
        assert np.abs(second.motion - first.motion).max() <= 1e-4, path.name


def test_any_hierarchy_channel_orders_end_sites_and_crlf():
    bvh = read_bvh(SMALL.replace("\n", "\r\n"))
    assert [j.name for j in bvh.joints] == ["hip", "knee", "arm", "hand"]
    assert bvh.joints[1].channels == ("Xrotation", "Zrotation", "Yrotation")
    assert bvh.joints[1].end_site == (0.0, -40.0, 0.0) and bvh.joints[3].channels == ("Zrotation",)
    assert bvh.nframes == 3 and bvh.motion.shape == (3, 16)
    again = read_bvh(write_bvh(bvh))
    assert np.allclose(again.motion, bvh.motion)
    motion = bvh_to_motion(bvh, collapse_static_root=False)
    assert motion.fps == pytest.approx(60.0, rel=1e-4)
    pos = motion_positions(motion)
    # the arm's position channels replace its OFFSET of 99 cm (Blender's rule)
    assert np.allclose(motion.skeleton.offsets[2], [0.1, 0.2, 0.0])
    # hip yaw of 10 degrees (Yrotation channel) carries the arm with it
    yaw = np.deg2rad(10.0)
    assert np.allclose(pos[0, 2] - pos[0, 0], [0.1 * np.cos(yaw), 0.2, -0.1 * np.sin(yaw)])
    # knee hangs 0.4 m below the hip in its rest pose (hip yaw does not move it)
    assert np.allclose(pos[0, 1], pos[0, 0] + [0, -0.4, 0])


def test_written_bvh_is_read_by_bvhio_with_same_world_positions(bandai1_files, tmp_path):
    bvhio = pytest.importorskip("bvhio")
    path = next(p for p in bandai1_files if "walk_normal" in p.name)
    motion = bvh_to_motion(read_bvh(path))
    out = tmp_path / "ours.bvh"
    out.write_text(write_bvh(motion_to_bvh(motion)))
    theirs = bvhio.readAsHierarchy(str(out))
    layout = theirs.layout()
    assert [j.Name for j, _, _ in layout] == list(motion.skeleton.joint_names)
    assert len(theirs.getKeyframeRange()) >= 1
    ours = motion_positions(motion)
    for frame in (0, motion.nframes // 2, motion.nframes - 1):
        theirs.loadPose(frame)
        got = np.array([list(j.PositionWorld) for j, _, _ in layout])
        assert np.abs(got - ours[frame]).max() < 1e-3
    assert read_bvh(out).nframes == motion.nframes


def test_motion_to_bvh_and_back_preserves_world_positions(bandai1_files):
    motion = bvh_to_motion(read_bvh(bandai1_files[0]))
    back = bvh_to_motion(read_bvh(write_bvh(motion_to_bvh(motion))), unit_scale=1.0)
    assert back.skeleton.joint_names == motion.skeleton.joint_names
    assert np.abs(motion_positions(back) - motion_positions(motion)).max() < 1e-5
    cm = bvh_to_motion(read_bvh(write_bvh(motion_to_bvh(motion, unit_scale=100.0))), unit_scale=0.01)
    assert np.abs(motion_positions(cm) - motion_positions(motion)).max() < 1e-5


@pytest.mark.parametrize(
    "mutate,message",
    [
        (lambda s: "", "empty"),
        (lambda s: s[: s.index("MOTION")], "MOTION"),
        (lambda s: s.rsplit("\n", 2)[0] + "\n", "truncated"),
        (lambda s: s.replace("Frames: 3", "Frames: 2"), "more frame lines"),
        (lambda s: s.replace("1.5 90 2 20", "1.5 90 2"), "declares 16 channels"),
        (lambda s: s.replace("1.5 90 2 20", "1.5 nan 2 20"), "NaN"),
        (lambda s: s.replace("1.5 90 2 20", "1.5 abc 2 20"), "non-numeric"),
        (lambda s: s.replace("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"), "declares 4 channels"),
        (lambda s: s.replace("OFFSET 0 -40 0\n    CHANNELS", "OFFSET 0 x 0\n    CHANNELS"), "expected a number"),
    ],
)
def test_bad_files_fail_with_a_clear_message(mutate, message):
    with pytest.raises(BvhError, match=message):
        read_bvh(mutate(SMALL) or " \n")


def test_error_names_the_line():
    bad = SMALL.replace("1.5 90 2 20", "1.5 nan 2 20")
    with pytest.raises(BvhError) as info:
        read_bvh(bad, source="clip.bvh")
    assert info.value.line == 30 and "clip.bvh line 30" in str(info.value)
