"""The artefact store: run directories, fingerprints, manifests, atomic commits and locks."""
