"""What the node runs, worked out before rclpy is imported: its settings
(:class:`NodeSettings`) and the rig (:class:`RigSetup`: a scenario, or a geometry held at its
home pose), every value checked."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..geometry import GEOMETRY_PRESETS, Geometry
from ..pose import Pose
from ..scenarios import SHIPPED_SCENARIOS
from .names import check_frame, check_namespace

__all__ = ["NodeSettings", "RigSetup", "FAKE_HARDWARE", "DEFAULT_RATE", "DIAGNOSTICS_HZ"]

FAKE_HARDWARE = ("kinematic", "mujoco")
DEFAULT_RATE = 1000.0  # Hz, a geometry's (a scenario has its own)
DIAGNOSTICS_HZ = 10.0


@dataclass(frozen=True)
class NodeSettings:
    """The node's settings (``stewart-dnn ros2``'s options): the topics' namespace, the
    control rate (None: the scenario's), a plant run inside the node in place of a rig
    (``"kinematic"``, ``"mujoco"``), whether it runs the scenario's path (else it holds the
    pose it starts at until a target arrives), the base frame's ``frame_id``, how long
    without a joint state is stale (s) and the actuators' acceleration limit (units/s²; None:
    none)."""

    namespace: str = "/stewart"
    rate: float | None = None
    fake_hardware: str | None = None
    follow: bool = False
    frame: str = "base"
    state_timeout: float = 0.02
    acceleration: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "namespace", check_namespace(self.namespace))
        check_frame(self.frame)
        if self.rate is not None and not (math.isfinite(self.rate) and 0 < self.rate <= 1e4):
            raise ValueError(f"rate: expected a rate in (0, 10000] Hz, got {self.rate!r}")
        if self.fake_hardware not in (None, *FAKE_HARDWARE):
            raise ValueError(f"fake_hardware: expected one of {', '.join(FAKE_HARDWARE)}, got "
                             f"{self.fake_hardware!r}")
        if self.acceleration is not None and not (math.isfinite(self.acceleration)
                                                  and self.acceleration > 0):
            raise ValueError(f"acceleration: expected a positive a_max, got "
                             f"{self.acceleration!r}")
        if not (math.isfinite(self.state_timeout) and self.state_timeout > 0):
            raise ValueError(f"state_timeout: expected a positive time (s), got "
                             f"{self.state_timeout!r}")

    def topic(self, name: str) -> str:
        """``name`` in the node's namespace."""
        return f"{self.namespace.rstrip('/')}/{name}"


@dataclass(frozen=True)
class RigSetup:
    """The rig the node drives: its scenario (sampled, on the network, at the node's rate;
    a geometry's holds its home pose) and whether it has a path of its own to follow."""

    scenario: Any  # stewart_dnn.scenario.Scenario
    has_path: bool

    @property
    def geometry(self) -> Geometry:
        return self.scenario.geometry

    @property
    def pose0(self) -> Pose:
        """Where a fake plant starts (a real rig starts wherever it is)."""
        return self.scenario.initial_pose

    @classmethod
    def of(cls, source: Any, settings: NodeSettings) -> RigSetup:
        """A shipped scenario or a scenario file; a geometry preset or a geometry file; or a
        built :class:`~stewart_dnn.scenario.Scenario` (``stewart-dnn cue --ros2``'s)."""
        from ..paths import Point
        from ..scenario import Scenario

        text = source.name if isinstance(source, Scenario) else str(source)
        if isinstance(source, Scenario):
            sc, has_path = source, True
        elif text in GEOMETRY_PRESETS and not Path(text).exists():
            geometry, has_path, sc = Geometry.preset(text), False, None
        elif text in SHIPPED_SCENARIOS:
            sc, has_path = Scenario.load(text), True
        else:
            try:
                sc, has_path = Scenario.load(text), True
            except ScenarioError as exc:
                try:
                    geometry, has_path, sc = Geometry.load(text), False, None
                except (ValueError, OSError) as other:
                    raise ScenarioError(f"{text}: neither a scenario ({exc}) nor a geometry "
                                        f"({other})") from None
        if sc is None:
            home = geometry.home()
            sc = Scenario(name=geometry.name, geometry=geometry, trajectory=Point(home.position),
                          eta=geometry.default_speed, rate=DEFAULT_RATE, initial_pose=home,
                          length_scale=geometry.size)
        sc = sc.with_overrides(mode="sampled", solver="dnn", gain=sc.sampled_gain,
                               rate=settings.rate,
                               plant=settings.fake_hardware or sc.plant)
        if settings.follow and not has_path:
            raise ScenarioError(f"--follow: {text} is a geometry, with no path to follow")
        return cls(sc, has_path)
