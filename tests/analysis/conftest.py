"""Synthetic run directories: config.toml and a trajectory.h5 written by the package's own
TrajectoryWriter, with made-up observables, (r)MSD and frames."""

import os

import numpy as np
import pytest

from taichigran.config import Config
from taichigran.io.h5md import TrajectoryWriter

D = 140e-6  # particle diameter [m]


def model_msd(lags, cage, v=0.02, diffusion=0.0):
    """Ballistic -> plateau ``cage`` [m^2] -> diffusive 6 D dt."""
    b = (v * lags) ** 2
    return b / (1.0 + b / cage) + 6.0 * diffusion * lags


def write_run(
    directory,
    n=120,
    frames=12,
    frame_interval=0.01,
    observable_interval=0.002,
    amplitude=2e-5,
    frequency=100.0,
    xmu=0.0,
    seed=1,
    with_msd=True,
    with_frames=True,
    dense_from=None,
    phi_noise=0.002,
    extra=None,
):
    """A run directory with config.toml and trajectory.h5; returns its path (extra: more config
    overrides, dotted keys).

    phi(t) relaxes from 0.58 towards 0.60 (+ noise by seed); frames hold a caged particle bed
    in a shaken container; /observables/msd holds model curves whose cage shrinks with t_w."""
    os.makedirs(directory, exist_ok=True)
    rng = np.random.default_rng(seed)
    overrides = {
        "particles.count": n,
        "box.size": [10 * D, 10 * D, 20 * D],
        "shaking.amplitude": amplitude,
        "shaking.frequency": frequency,
        "shaking.duration": (frames - 1) * frame_interval,
        "contact.xmu": xmu,
        "run.seed": seed,
        "output.frame_interval": frame_interval,
        "output.observable_interval": observable_interval,
        "output.msd_waiting_times": [0.0, 0.02, 0.04],
    }
    overrides.update(extra or {})
    if dense_from:
        overrides["initial.from"] = dense_from
        overrides["initial.at_packing_fraction"] = 0.604
    cfg = Config().replace(overrides)
    with open(os.path.join(directory, "config.toml"), "w") as fh:
        fh.write(cfg.to_toml())
    duration = (frames - 1) * frame_interval
    omega_c = 2 * np.pi * frequency
    t_obs = np.arange(0, duration + 1e-12, observable_interval)
    s_obs = np.round(t_obs / 1e-6).astype(np.int64)
    phi = 0.60 - 0.02 * np.exp(-t_obs / 0.05) + phi_noise * rng.standard_normal() * (1 - np.exp(-t_obs / 0.02))
    observables = {
        "packing_fraction_centers": phi, "packing_fraction_surfaces": phi * 0.93,
        "packing_fraction_bulk": phi * 1.02, "packing_fraction_core": phi * 1.03,
        "container_offset": amplitude * np.sin(omega_c * t_obs),
        "container_velocity": amplitude * omega_c * np.cos(omega_c * t_obs),
        "kinetic_energy_translational": np.full(len(t_obs), 1e-12), "kinetic_energy_rotational": np.zeros(len(t_obs)),
        "coordination_number": np.full(len(t_obs), 5.5),
    }
    tws = np.array([0.0, 0.02, 0.04])
    lags = np.logspace(-6, np.log10(duration), 40)
    layout = {"waiting_times": tws, "lags": lags, "lag_steps": np.round(lags / 1e-6).astype(np.int64),
              "per_particle_lags": np.array([0.01]), "body_point_radius": D / 2}
    t_fr = np.arange(frames if with_frames else 0) * frame_interval
    s_fr = np.round(t_fr / 1e-6).astype(np.int64)
    side = 10 * D
    base = np.column_stack([rng.uniform(D / 2, side - D / 2, n), rng.uniform(D / 2, side - D / 2, n),
                            rng.uniform(D / 2, 8 * D, n)])
    w = amplitude * np.sin(omega_c * t_fr)
    wv = amplitude * omega_c * np.cos(omega_c * t_fr)
    frames = len(t_fr)
    jitter = 0.01 * D * rng.standard_normal((frames, n, 3))
    pos = base[None] + jitter
    pos[..., 2] += w[:, None]
    vel = 1e-3 * rng.standard_normal((frames, n, 3))
    vel[..., 2] += wv[:, None]
    spin = rng.normal(0, 50.0, (n, 3)) if xmu > 0 else np.zeros((n, 3))
    omega = np.broadcast_to(spin, (frames, n, 3))
    # exact orientations for a constant spin
    ang = np.linalg.norm(spin, axis=1)
    axis = np.divide(spin, ang[:, None], out=np.zeros_like(spin), where=ang[:, None] > 0)
    half = 0.5 * ang[None, :] * t_fr[:, None]
    quat = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis[None]], axis=2)
    offset = np.column_stack([np.zeros(frames), np.zeros(frames), w])
    with TrajectoryWriter(os.path.join(directory, "trajectory.h5"), radius=np.full(n, D / 2),
                          mass=np.full(n, 1600 * np.pi * D**3 / 6), config=cfg,
                          msd_layout=layout if with_msd else None) as writer:
        for k in range(len(t_obs)):
            writer.write_observables(int(s_obs[k]), float(t_obs[k]), {name: v[k] for name, v in observables.items()})
        if with_msd:
            cage = (0.02 * D) ** 2 / (1 + tws / 0.02)
            trans = np.stack([model_msd(lags, c, diffusion=1e-12) for c in cage])
            trans[tws[:, None] + lags[None, :] > duration + 1e-12] = np.nan
            rot = 1e-4 * trans * (1 + lags / 1e-3) if xmu > 0 else np.zeros_like(trans)
            writer.write_msd({"translational": trans * (1 + 0.05 * np.sin(omega_c * lags) ** 2),
                              "translational_container": trans, "rotational": rot,
                              "rotational_vector": 0.8 * rot, "body_point": 0.6 * rot},
                             packing_fraction=np.interp(tws, t_obs, phi))
        for k in range(frames):
            writer.write_frame(int(s_fr[k]), float(t_fr[k]), position=pos[k], velocity=vel[k],
                               angular_velocity=omega[k], orientation=quat[k],
                               box_edges=[side, side, 20 * D], box_offset=offset[k])
    return str(directory)


@pytest.fixture
def make_run(tmp_path):
    def make(name="run", **kwargs):
        return write_run(tmp_path / name, **kwargs)

    return make
