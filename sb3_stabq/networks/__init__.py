"""The networks: normalized layers, the batched critic ensemble, the actors, flows and densities, and the policy that
holds them. Imports torch and SB3 only (docs/misc/architecture.md)."""
