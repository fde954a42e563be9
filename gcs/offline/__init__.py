"""What runs without a station: the paper's reproduction (:mod:`.paper`, ``gcs reproduce``) and
the benchmarks (:mod:`.bench`, ``gcs bench``)."""
