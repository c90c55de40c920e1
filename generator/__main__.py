"""`python -m generator` is the `plasterbench` command."""

from generator.cli.app import main

raise SystemExit(main())
