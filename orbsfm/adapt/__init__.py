"""Selective online adaptation at test time."""
