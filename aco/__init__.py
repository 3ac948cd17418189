"""Single-agent grid path planning: IACA, Ant System, Ant Colony System, exact references."""
