"""The supervisor: reads app files, starts modules in dependency order, waits for readiness,
restarts by policy, multiplexes logs and stops everything cleanly (`cgda run`, `cgda ls`)."""
