"""``python -m hoisttwin``: the command line."""

from hoisttwin.cli import main

raise SystemExit(main())
