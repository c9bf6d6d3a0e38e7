"""One small module per group of routes; each exports `router`."""
