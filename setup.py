"""Package discovery: every package under src/ (a hand-kept list once left two out of the
wheel), plus the deck templates, which live at the top of the repository (templates/) and
install as packcli.templates. Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(packages=find_packages("src") + ["packcli.templates"],
      package_dir={"": "src", "packcli.templates": "templates"})
