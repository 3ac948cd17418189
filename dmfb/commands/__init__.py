"""One module per ``dmfb`` subcommand; each defines ``register(subparsers)``."""
