"""Packaging glue: ship the top-level shaders/ and scenes/ folders inside the wheel.

The design card puts shaders/ and scenes/ beside anima_app/. In a wheel they become the
data packages anima_app.shaders and anima_app.scenes; anima_app.resources finds them in a
source checkout and in an installed wheel alike.
"""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["anima_app", "anima_app.*"])
    + ["anima_app.shaders", "anima_app.scenes"],
    package_dir={"anima_app.shaders": "shaders", "anima_app.scenes": "scenes"},
    package_data={
        "anima_app": ["data/*", "data/**/*"],
        "anima_app.shaders": ["*.vert", "*.frag", "*.geom", "*.glsl"],
        "anima_app.scenes": ["*.json", "*/*.json", "*/*.glb", "*/*/*.json"],
    },
)
