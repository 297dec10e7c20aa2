"""A tiny run preset (60 spheres, a few ms of shaking, one thread): the input of the CLI tests."""

TINY = """
[particles]
count = 60
[box]
size = [0.0008, 0.0008, 0.0008]
[run]
dt = 1e-6
threads = 1
[settle]
max_time = 0.2
[shaking]
duration = {duration}
[output]
frame_interval = 0.0005
observable_interval = 0.0005
msd_waiting_times = [0.0]
msd_per_particle_lags = [0.0005]
checkpoint_every = {checkpoint_every}
analyze = false
"""


def write_tiny(folder, duration=2e-3, checkpoint_every=0.0, name="tiny.toml"):
    path = folder / name
    path.write_text(TINY.format(duration=duration, checkpoint_every=checkpoint_every))
    return path
