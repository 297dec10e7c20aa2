"""Synthetic run directories written with h5py in the layout of docs/output-format.md."""

import os

import h5py
import numpy as np
import pytest

from taichigran.config import Config

D = 140e-6  # particle diameter [m]


def _element(group, name, steps, times, values, unit):
    g = group.create_group(name)
    g.create_dataset("step", data=np.asarray(steps, dtype=np.int64))
    g.create_dataset("time", data=np.asarray(times, dtype=float))
    ds = g.create_dataset("value", data=np.asarray(values))
    ds.attrs["unit"] = unit
    return g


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
    with h5py.File(os.path.join(directory, "trajectory.h5"), "w") as f:
        f.create_group("h5md").attrs["version"] = [1, 1]
        f["h5md"].create_group("creator").attrs["name"] = "taichigran"
        obs = f.create_group("observables")
        t_obs = np.arange(0, duration + 1e-12, observable_interval)
        s_obs = np.round(t_obs / 1e-6).astype(np.int64)
        phi = 0.60 - 0.02 * np.exp(-t_obs / 0.05) + phi_noise * rng.standard_normal() * (1 - np.exp(-t_obs / 0.02))
        _element(obs, "packing_fraction_centers", s_obs, t_obs, phi, "")
        _element(obs, "packing_fraction_surfaces", s_obs, t_obs, phi * 0.93, "")
        _element(obs, "packing_fraction_bulk", s_obs, t_obs, phi * 1.02, "")
        _element(obs, "container_offset", s_obs, t_obs, amplitude * np.sin(omega_c * t_obs), "m")
        _element(obs, "container_velocity", s_obs, t_obs, amplitude * omega_c * np.cos(omega_c * t_obs), "m s-1")
        if with_msd:
            m = obs.create_group("msd")
            tws = np.array([0.0, 0.02, 0.04])
            lags = np.logspace(-6, np.log10(duration), 40)
            m["waiting_times"] = tws
            m["lags"] = lags
            m["lag_steps"] = np.round(lags / 1e-6).astype(np.int64)
            m["packing_fraction"] = np.interp(tws, t_obs, phi)
            cage = (0.02 * D) ** 2 / (1 + tws / 0.02)
            trans = np.stack([model_msd(lags, c, diffusion=1e-12) for c in cage])
            trans[tws[:, None] + lags[None, :] > duration + 1e-12] = np.nan
            m["translational"] = trans * (1 + 0.05 * np.sin(omega_c * lags) ** 2)
            m["translational_container"] = trans
            if xmu > 0:
                rot = 1e-4 * trans * (1 + lags / 1e-3)
                m["rotational"] = rot
                m["rotational_vector"] = 0.8 * rot
                m["body_point"] = 0.6 * rot
            else:
                for k in ("rotational", "rotational_vector", "body_point"):
                    m[k] = np.zeros_like(trans)
            m.attrs["body_point_radius"] = D / 2
            pp = m.create_group("per_particle")
            pp["lags"] = np.array([0.01])
            for k in ("translational", "translational_container", "rotational", "rotational_vector", "body_point"):
                pp[k] = np.full((len(tws), 1, n), np.nan)
        part = f.create_group("particles/all")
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
        omega = np.broadcast_to(spin, (frames, n, 3)).copy()
        # exact orientations for a constant spin
        ang = np.linalg.norm(spin, axis=1)
        axis = np.divide(spin, ang[:, None], out=np.zeros_like(spin), where=ang[:, None] > 0)
        half = 0.5 * ang[None, :] * t_fr[:, None]
        quat = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis[None]], axis=2)
        box = part.create_group("box")
        box.attrs["dimension"] = 3
        _element(box, "edges", s_fr, t_fr, np.tile([side, side, 20 * D], (frames, 1)), "m")
        _element(box, "offset", s_fr, t_fr, np.column_stack([np.zeros(frames), np.zeros(frames), w]), "m")
        _element(part, "position", s_fr, t_fr, pos, "m")
        _element(part, "velocity", s_fr, t_fr, vel, "m s-1")
        _element(part, "angular_velocity", s_fr, t_fr, omega, "s-1")
        _element(part, "orientation", s_fr, t_fr, quat, "")
        part.create_dataset("radius", data=np.full(n, D / 2)).attrs["unit"] = "m"
        part.create_dataset("mass", data=np.full(n, 1600 * np.pi * D**3 / 6)).attrs["unit"] = "kg"
        part.create_dataset("id", data=np.arange(n))
        params = f.create_group("parameters")
        params.attrs["config_toml"] = cfg.to_toml()
    return str(directory)


@pytest.fixture
def make_run(tmp_path):
    def make(name="run", **kwargs):
        return write_run(tmp_path / name, **kwargs)

    return make
