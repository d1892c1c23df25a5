"""Design analyses of a hexapod, vectorised over poses: kinematic indices, statics,
workspace, singularities and speed capability (``docs/analysis.md``).

Every function takes a :class:`Geometry` and a batch of poses, positions ``(N, 3)`` (m,
base frame) and rotations ``(N, 3, 3)`` (or one ``(3, 3)`` for all, default ``I``), and
returns arrays with a leading axis ``N``. The Jacobian is ``A1`` of eq (19) read with ``ω``
(errata 2), from the compiled :func:`~stewart_dnn._kernels.jacobian_batch`; singular values
and the speed capability are compiled kernels too.

Conventions:

* **Statics.** A leg force ``f_i > 0`` pushes the platform away from the base along the leg
  unit vector ``u_i = d_i / r_i``. With ``ṙ = A1 π̇``, virtual work (``fᵀ ṙ = wᵀ π̇``) makes
  the wrench the legs exert on the platform ``w = A1ᵀ f``: force (N), then moment (N m)
  about the platform origin ``p``, both in the base frame. On a rotary (6-RSS) geometry
  ``A1`` is the actuator Jacobian ``J_a`` (``θ̇ = J_a π̇``, ``docs/rotary.md``) and ``f``
  are the servo torques (N m, positive the way θ grows): ``w = J_aᵀ f`` by the same
  virtual work.
* **Speed capability.** With ``|τ_i| ≤ η`` (eq 22's speed bound), the velocities of the
  end-effector point ``e'`` (``A2 = [I3, −[R e']×]``, eq 20) that the legs can produce are
  the zonotope ``A2 A1⁻¹ [−η, η]⁶`` when the rotation is free (the redundancy that eq (23)
  exploits), and ``{v : |A1ᵥ v| ≤ η}`` when it is held (``ω = 0``).

Also here, for the same audience: :func:`minimum_speed_bound` and :func:`is_feasible`
(the LPs of :mod:`stewart_dnn.solvers.exact`), re-exported.

The modules, by concern: ``batch`` (arguments and Jacobians of a batch of poses),
``conditioning`` (indices), ``statics`` (forces), ``speed`` (speed capability),
``workspaces`` (reachability, maps), ``singular`` (singular poses), ``figures``,
``benchmark``; ``names`` (the index names, importing nothing). Every public name is
re-exported here and loaded on first use (PEP 562), so that ``names`` stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .names import INDEX_NAMES
from .names import KINEMATIC_INDICES as KINEMATIC_INDICES
from .names import SPEED_INDICES as SPEED_INDICES

if TYPE_CHECKING:
    from ..solvers.exact import is_feasible, minimum_speed_bound
    from .batch import MAX_CONDITION as MAX_CONDITION
    from .batch import euler_matrices, load_geometry
    from .benchmark import workspace_bench
    from .conditioning import indices
    from .figures import workspace_figures
    from .singular import SingularPoses, singularities
    from .speed import required_speed_bound, speed_capability
    from .statics import GRAVITY, gravity_leg_forces, leg_forces, platform_wrench
    from .workspaces import (
        WorkspaceMap,
        default_box,
        orientation_workspace,
        reachability,
        workspace,
        workspace_grid,
    )

# name -> the module of this package (or of the package) that defines it
_EXPORTS = {
    "MAX_CONDITION": ".batch",
    "euler_matrices": ".batch",
    "load_geometry": ".batch",
    "indices": ".conditioning",
    "GRAVITY": ".statics",
    "gravity_leg_forces": ".statics",
    "leg_forces": ".statics",
    "platform_wrench": ".statics",
    "required_speed_bound": ".speed",
    "speed_capability": ".speed",
    "WorkspaceMap": ".workspaces",
    "default_box": ".workspaces",
    "orientation_workspace": ".workspaces",
    "reachability": ".workspaces",
    "workspace": ".workspaces",
    "workspace_grid": ".workspaces",
    "SingularPoses": ".singular",
    "singularities": ".singular",
    "workspace_bench": ".benchmark",
    "workspace_figures": ".figures",
    "is_feasible": "..solvers.exact",
    "minimum_speed_bound": "..solvers.exact",
}

__all__ = [
    "GRAVITY", "INDEX_NAMES", "SingularPoses", "WorkspaceMap", "default_box", "euler_matrices",
    "gravity_leg_forces", "indices", "is_feasible", "leg_forces", "load_geometry",
    "minimum_speed_bound", "orientation_workspace", "platform_wrench", "reachability",
    "required_speed_bound", "singularities", "speed_capability", "workspace", "workspace_bench",
    "workspace_figures", "workspace_grid",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # once loaded, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
