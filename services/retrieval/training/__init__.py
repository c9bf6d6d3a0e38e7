"""Training of the retrieval models (never imported by the service once its artifacts are built)."""
