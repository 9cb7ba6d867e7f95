"""What users drive ROBI through: the command line (``cli``) and the web app (``web``)."""
