"""ROBI."""
