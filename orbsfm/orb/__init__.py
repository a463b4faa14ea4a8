"""The ORB stage: sparse ORB per prepared frame, cached once per parameter set
(``orb/{orb_id}/{dataset}/{sequence}.zarr``), densified on the training device."""
