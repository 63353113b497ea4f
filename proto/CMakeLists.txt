# proto/: the wire schema of the coordinator, the workers and the CLI.
