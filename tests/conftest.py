import numpy as np
import pytest
from hypothesis import strategies as st

from stewart_dnn import Geometry, Pose
from stewart_dnn.pose import so3_exp


@pytest.fixture
def paper() -> Geometry:
    return Geometry.paper()


def random_pose_near(geometry: Geometry, rng: np.random.Generator, dp: float = 0.1,
                     dang_deg: float = 15.0) -> Pose:
    """A pose within ±dp (m) per axis and a rotation of at most dang_deg from home."""
    home = geometry.home()
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    ang = np.deg2rad(dang_deg) * rng.uniform(0, 1)
    return Pose(home.position + rng.uniform(-dp, dp, 3), so3_exp(ang * axis))


@st.composite
def symmetric_geometries(draw):
    rb = draw(st.floats(0.3, 1.0))
    rp = draw(st.floats(0.2, 0.9)) * rb
    beta = draw(st.floats(5.0, 60.0))
    gamma = draw(st.floats(5.0, 60.0))
    h = draw(st.floats(0.6, 1.4)) * rb
    return Geometry.symmetric(rb, rp, beta, gamma, home_height=h)
