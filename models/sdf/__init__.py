"""The grop_drake model package (SDF, package.xml, *.dmd.yaml, *.scenarios.yaml).

Data only: this folder is the top-level ``models/sdf/`` of the repository, installed as the
``grop_drake.models`` package so that a wheel carries it (see ``grop_drake.resources``).
"""
