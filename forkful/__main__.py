"""``python -m forkful`` is the ``forkful`` command."""

from forkful.server.cli import main

raise SystemExit(main())
