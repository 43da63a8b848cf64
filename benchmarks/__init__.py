"""Speed and comparison scripts, run as ``python benchmarks/NAME.py`` (see README.md here).

A package only so that tests can import a script's helpers as ``benchmarks.NAME``; it is not
part of the wheel (``[tool.setuptools.packages.find] include = ["emdp_drive*"]``).
"""
