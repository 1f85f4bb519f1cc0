"""``python -m forkful`` is the ``forkful`` command."""

from forkful.cli.main import main

raise SystemExit(main())
