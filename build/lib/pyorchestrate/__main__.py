"""`python -m pyorchestrate` is the CLI."""

from pyorchestrate.cli import main

raise SystemExit(main())
