"""The motion database: one read-only, versioned artifact built once from BVH files.

Float32 arrays that can be memory-mapped (local rotations, root trajectory, world joint
positions, foot contacts) plus metadata (clip table, skeleton, licence and attribution),
versioned by a content hash of the sources. Retrieval and blender both open it; messages
between them carry clip references, not poses.
"""

from motiondb.database import MotionDatabase, open_database

__all__ = ["MotionDatabase", "open_database"]
