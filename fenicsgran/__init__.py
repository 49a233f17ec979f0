"""fenicsgran: a FEniCSx solver for dry granular materials with viscoplastic regularization."""
