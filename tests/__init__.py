"""The test suite; its folders mirror the package (tests/world/ tests grop_drake/world/, ...)."""
