"""I/O-side helpers shared by stages: provenance records, source tracking."""
