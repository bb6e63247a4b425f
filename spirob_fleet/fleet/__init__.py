"""The fleet on Zenoh: key space (keys), network settings (network), payloads (codec), the device
agent (agent, ops, events, watchdog), the client (client) and process runners (runner)."""
