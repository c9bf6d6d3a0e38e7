"""The motion core: conventions and small pure functions every service shares.

Conventions, stated once and tested in tests/motioncore:
- Units are metres, Y is up, the frame is right-handed. The ground is the (x, z) plane.
- A facing angle is in degrees about +Y, 0 = facing +Z, 90 = facing +X.
- Quaternions are unit (w, x, y, z), real part first.
- 6D rotation = the first two columns of the rotation matrix (Zhou et al. 2019), (..., 6) as
  [col0, col1] flattened.
- Rotations are local to the parent joint unless the name says `global`.
- The canonical rate is 30 frames per second; anything else is resampled on the way in.
- Arrays never get mutated in place by these functions; shapes are documented as (T, J, 4) etc.
"""

CANONICAL_FPS = 30.0
