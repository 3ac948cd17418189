"""Multi-droplet routing over a time-expanded view of a subproblem."""
