"""The tables layer: design tables read from the results store (``design_table``) and the store
access every upper layer goes through (``store_access``: cache path, opening the store,
simulating a study into it, task selection). Imports ``simulation`` and ``milpdesign.model``.
"""
