"""The one thing pyproject.toml cannot declare: the bundled presets as package data.

Their source is ``presets/`` at the top of the tree (where a clone runs them from); the built
package carries them as ``taichigran/presets/``, where an installed taichigran finds them
(:func:`taichigran.config.presets_dir`). The metadata is in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["taichigran", "taichigran.*"]) + ["taichigran.presets"],
    package_dir={"taichigran.presets": "presets"},
    package_data={"taichigran.presets": ["*.toml"]},
)
