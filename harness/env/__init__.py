"""A task steps: robosuite's Lift and PickPlaceCan (and any Gymnasium id) behind one reset/step
contract, the fast step, and the observation keys and presets.

May import: harness' top-level modules (config, errors, store, palette, value_range). Never
harness.data, harness.train or harness.run (tests/test_import_graph.py checks it)."""
