"""One module per `hot` subcommand; each defines register(subparsers)."""
