"""The Zenoh router every service connects to (loopback only by default)."""
