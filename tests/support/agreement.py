"""Agreement of two states to round-off (the engine against LAMMPS, the numpy reference, or
itself with another summation order)."""

import numpy as np

POSITION_RTOL = 1e-12  # of the box edge
VELOCITY_RTOL = 1e-10  # of the largest |v| component, likewise for omega


def state_errors(a: dict, b: dict, box: float) -> dict:
    """Largest differences of a and b: positions relative to the box edge [m], velocities and
    angular velocities relative to the largest component of b's."""
    scale = {k: np.abs(b[k]).max() for k in ("velocity", "angular_velocity")}
    return {
        "position": float(np.abs(a["position"] - b["position"]).max() / box),
        "velocity": float(np.abs(a["velocity"] - b["velocity"]).max() / scale["velocity"]),
        "angular_velocity": float(np.abs(a["angular_velocity"] - b["angular_velocity"]).max()
                                  / scale["angular_velocity"]),
    }


def assert_round_off(err: dict):
    assert err["position"] < POSITION_RTOL, err
    assert err["velocity"] < VELOCITY_RTOL, err
    assert err["angular_velocity"] < VELOCITY_RTOL, err
