"""The web API's routers, one per tag: models, bicycles, runs and analysis.

:func:`robi.interfaces.web.app.create_app` includes them; each route takes the app's state
through the dependencies of :mod:`._common` and calls the library for the work itself.
"""
