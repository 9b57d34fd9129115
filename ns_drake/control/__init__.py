"""Controllers (LeafSystems) and the projection math they share."""
