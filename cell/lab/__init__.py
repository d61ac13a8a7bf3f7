"""The lab: what only simulation can do, beside the controller and never inside it.

Scenario suites (scenes spawned, scored with ground truth after the fact), the sim experiment tools
(coverage, grasp trials and the CNN's dataset, the pick demo, world pictures and benchmarks).
The only package of the controller's that may import ``drivers.sim`` (tests/test_import_rules.py).
"""
