"""Names shared by every layer: the mesh types, their labels in the field's words,
the relief parameters of each mesh and the grid axis that selects a gear system.

One place, so that the physics, the engine and the analysis spell them alike.
"""

from __future__ import annotations

__all__ = [
    "MESHES",
    "MESH_LABELS",
    "RELIEF_AMOUNTS",
    "RELIEF_PARAMETERS",
    "RELIEF_STARTS",
    "SPEED_AXES",
    "SYSTEM_AXIS",
]

MESHES = ("sun", "ring")  # the mesh types: sun-planet and ring-planet
MESH_LABELS = {"sun": "sun-planet", "ring": "ring-planet"}
# Linear tip and root relief of each mesh type: its amount [m] and start roll angle [rad].
RELIEF_AMOUNTS = tuple(f"{mesh}_tpm_amount" for mesh in MESHES)
RELIEF_STARTS = tuple(f"{mesh}_tpm_start" for mesh in MESHES)
RELIEF_PARAMETERS = ("sun_tpm_amount", "sun_tpm_start", "ring_tpm_amount", "ring_tpm_start")
SYSTEM_AXIS = "system"  # the grid axis over gear systems (presets or system files)
# The time domain's sweep axis, one of: the mesh frequency, or the input member's speed.
SPEED_AXES = ("mesh_frequency", "input_speed")
