"""``python -m robi``: the ``robi`` command line."""

from robi.interfaces.cli import main

main()
