"""``python -m services.router``: the stack's Zenoh router."""

from services.router.router import main

raise SystemExit(main())
