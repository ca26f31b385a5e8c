"""A peer's benchmark re-implemented from its specification (docs/peers.md)."""
