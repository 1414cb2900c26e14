"""``explore``: a trial explorer in the browser, served from a run's DuckDB log (docs/explore.md).

``server`` is the HTTP server (standard library only), ``data`` the JSON it answers with, and
``static/`` the page (vanilla JavaScript on canvas, no build step)."""
