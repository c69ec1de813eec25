"""The model layer: the design vocabulary as plain values, validated where they are read.

Catalogs (``catalog``), study files (``study``) and their maps (``maps``), the fleet value
(``fleet``), the resource model (``resources``: least-cost batteries, mass), objectives and
budgets (``objectives``), the design problem a solver takes (``problem``), the Front a solver
returns (``front``), input validation (``validation``, ``errors``) and where the bundled data
lives (``bundled``). Imports only ``simulation`` (robot and map values) and itself.
"""
