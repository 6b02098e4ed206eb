"""Flight logs: PX4 ULog and ETH-style CSV in, identification and replay out (docs/logs.md)."""
