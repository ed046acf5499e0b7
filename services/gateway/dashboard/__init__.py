"""The operator's dashboard served by the gateway: static pages in ``static/`` and read-only JSON views.

``views`` assembles what a page shows from the gateway's records (plain Python over the store), ``replay``
renders a task's recorded motion to an animated image, ``routes`` is the thin FastAPI adapter. The page
is plain HTML, CSS and JavaScript (no build step, no CDN) and talks to the public API and to these views
with the API key the user typed (stored in the browser, sent as ``Authorization: Bearer``).
"""
