"""Bridge: typed messages and Zenoh transport shared by every node."""
