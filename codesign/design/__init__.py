"""Where a design is described: the morphology spec (read, validated, changed)."""
