"""`python -m generator` is the `plasterbench` command."""

from .cli import main

raise SystemExit(main())
