"""Wire messages: the one place where what crosses a service boundary is defined.

Versioned by sub-package (`proto.v1`). Every field has a comment with its unit, axis or rate.
Conventions (see motioncore): metres, Y up, right-handed, ground = (x, z) plane, facing in
degrees with 0 = +Z and 90 = +X, quaternions (w, x, y, z), 30 frames per second.
"""
