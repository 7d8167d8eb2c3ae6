"""Test-session settings shared by every test module.

Drake's pip wheel registers ``drake_models`` as a network-only remote package in every
PackageMap, and ``DRAKE_ALLOW_NETWORK=meshcat`` alone makes constructing any Parser throw.
We therefore allow Meshcat plus lazy package fetching, and prove that nothing is fetched
(tests/test_offline.py: an empty XDG_CACHE_HOME stays empty; no file names drake_models).
"""

import os

os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat:package_map"
