"""`python -m tippe_bif` is the `tippe-bif` command."""

from tippe_bif.cli import main

raise SystemExit(main())
