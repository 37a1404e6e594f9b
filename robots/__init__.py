"""The shipped robot descriptions, one TOML per robot.

This folder is installed as the package ``dq_taskspace.robot.data`` (``package-dir`` in
pyproject.toml), so the TOMLs travel inside the wheel and ``dq_taskspace.robot.model`` reads
them through :mod:`importlib.resources`. Add a robot by adding ``<name>.toml`` here (see
README.md, "Robots"); nothing else needs to change.
"""
