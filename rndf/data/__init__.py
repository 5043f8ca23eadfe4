"""Stage outputs derived from object instances: SDF samples and NDF training shards."""
