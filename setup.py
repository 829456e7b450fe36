"""Package list for setuptools (the rest of the metadata is in pyproject.toml).

The landing page's files stay in the top-level ``static/`` of the checkout and ship as the
package ``app.static`` (``package_dir`` maps it), so ``importlib.resources.files("app.static")``
finds them both in an editable install and in an installed wheel. pyproject.toml alone cannot
say this: ``packages.find`` only finds packages whose directories sit under their parents.
"""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["app*", "kinematics*", "robots*"]), "app.static"],
    package_dir={"app.static": "static"},
)
