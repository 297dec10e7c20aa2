"""taichigran.config.validation: the checks of a whole config, one InputError naming the key."""

import pytest

from taichigran.config import Config
from taichigran.errors import InputError


@pytest.mark.parametrize("overrides, message", [
    ({"particles.count": 0}, "particles.count must be >= 1"),
    ({"particles.diameter": -1e-4}, "particles.diameter must be positive and finite"),
    ({"particles.polydispersity": 1.0}, "must be < 1 for a uniform distribution"),
    ({"particles.distribution": "gaussian", "particles.polydispersity": 0.4}, "must be < 0.4 for a gaussian"),
    ({"box.size": [1e-3, 1e-3]}, "box.size must have 3 lengths"),
    ({"box.size": [1e-4, 1e-3, 1e-3]}, "is not larger than the largest particle"),
    ({"particles.count": 100000}, "do not fit in box.size"),
    ({"contact.xmu": 0.1, "contact.kt": 0.0}, "contact.kt must be positive when contact.xmu > 0"),
    ({"contact.dampflag": 2}, "contact.dampflag must be 0 or 1"),
    ({"shaking.kind": "taps", "shaking.tap_duration": 2e-3, "shaking.tap_period": 1e-3},
     "shaking.tap_duration (0.002 s) must not exceed shaking.tap_period (0.001 s)"),
    ({"gravity.schedule": "piecewise", "gravity.times": [0.0, 0.0], "gravity.values": [9.81, 1.0]},
     "gravity.times must be finite and strictly increasing"),
    ({"gravity.schedule": "piecewise", "gravity.times": [0.0], "gravity.values": [9.81, 1.0]},
     "gravity.times and gravity.values must have the same length"),
    ({"run.arch": "vulkan"}, "the engine computes in f64, which Taichi's vulkan backend does not compile"),
    ({"run.arch": "tpu"}, "run.arch must be one of cpu, cuda, gpu"),
    ({"run.threads": -1}, "run.threads must be >= 0"),
    ({"output.msd_per_particle_lags": [0.0]}, "output.msd_per_particle_lags must be positive"),
    ({"output.msd_lags_per_decade": 0}, "output.msd_lags_per_decade must be >= 1"),
    ({"initial.at_packing_fraction": 0.8}, "initial.at_packing_fraction must be below 0.75"),
    ({"initial.at_packing_fraction": 0.6, "initial.at_packing_fraction_rise": 0.01}, "set one, not both"),
    ({"initial.packing_definition": "volume"}, "initial.packing_definition must be one of centers, surfaces"),
])
def test_an_invalid_config_is_one_input_error_naming_the_key(overrides, message):
    with pytest.raises(InputError) as info:
        Config().replace(overrides)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_default_config_is_valid_and_a_bed_that_fits_passes():
    Config().replace({"particles.count": 1500, "box.size": [0.00169] * 3})
