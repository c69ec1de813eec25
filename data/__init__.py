"""The bundled catalogs (``catalogs/*.csv``) and case studies (``studies/*.toml``), installed as
the package ``milpdesign.data`` (see pyproject.toml) and read through ``importlib.resources``."""
