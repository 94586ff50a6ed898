"""``python -m hoisttwin.cli``: the command line."""

from hoisttwin.cli import main

raise SystemExit(main())
