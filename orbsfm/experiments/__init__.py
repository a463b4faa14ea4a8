"""Experiments over the whole pipeline: the learning harness that the learning tests and the
learning benchmarks share (:mod:`~orbsfm.experiments.learning`). Above every stage: it
renders, prepares, trains and scores."""
