# Named GROP scenarios. Each entry is a grop_drake.scenario.Scenario; unspecified fields keep
# their defaults. Select one with --scenario_name, override with --scenario_text.

banquet:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml

# Same world with people seated on some chairs (the paper's dynamic obstacles).
banquet_people:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  environment:
    people_probability: 0.4

# Exact base placement (no noise): feasibility heatmaps become binary.
banquet_no_noise:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  noise:
    kind: none
