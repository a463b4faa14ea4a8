"""Tables I-III from metric files: what each table is (spec), the cells and their spread, the claims.
Where each number came from is :mod:`orbsfm.provenance`'s (the tables read it)."""
