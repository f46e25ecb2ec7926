"""What every workflow runs on, below every feature package: child processes and the controller
process, the LCM client (one commander), the command phases, commander-lapse recovery, the
heartbeat keeper, network namespaces, argument types, failures and exit codes."""
