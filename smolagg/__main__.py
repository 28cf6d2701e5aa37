"""``python -m smolagg`` runs the command-line interface."""

from smolagg.cli import main

raise SystemExit(main())
