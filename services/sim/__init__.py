"""The PyBullet simulator: a pure-ish plant core (``plant``) and its bus shell (``service``)."""
