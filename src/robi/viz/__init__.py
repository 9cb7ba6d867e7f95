"""Figures and drawings (``plots``, matplotlib) and the 3D scene of the web view (``scene``)."""
