"""ParoLab server: REST API (``app.api``), browser lab (``app.lab``), hardware (``app.hardware``)
and the command line (``python -m app``). No maths here: everything is asked of ``robots/``."""
