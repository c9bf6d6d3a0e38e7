"""Training and offline evaluation of the blender models (never imported by the service at run time)."""
