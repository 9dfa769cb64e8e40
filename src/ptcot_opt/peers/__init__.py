"""Adapters to peer tools (BlueSky), available when the optional extra is installed."""
