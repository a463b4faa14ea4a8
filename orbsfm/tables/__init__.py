"""Tables I-III from metric files, their provenance chains, and the audit."""
