"""Scripted demonstrations in simulation: objects moved over the simulator's RPC, as a person would."""
