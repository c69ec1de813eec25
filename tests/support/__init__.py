"""Shared helpers of the test suite (fixture modules, never test files): robot specs, synthetic and
hand-made design tables, analytic stand-in runs, planner and report-text checks, and the
command-line error checks."""
