"""``python -m sea_multilink`` runs the command line."""

from sea_multilink.cli import main

raise SystemExit(main())
