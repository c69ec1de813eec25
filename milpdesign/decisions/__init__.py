"""The decisions layer: what a designer asks of fronts, as values (no figures, no pages).

A study's fronts, queries and the report's analyses (``study_fronts``), the dual query
(``dual_query``), phase diagrams (``phase``), the heterogeneity comparison (``heterogeneity``),
quality indicators of fronts (``indicators``) and the trajectories of one design (``trajectory``).
Imports the solvers and every layer below them; the report layer draws what these return.
"""
