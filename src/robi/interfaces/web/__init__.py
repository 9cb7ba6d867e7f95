"""ROBI's web app: a FastAPI JSON API and the browser front end (``robi serve``)."""
