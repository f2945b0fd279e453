"""System identification of the pendulum (seed 002 sec. IV, Algorithm 1): experiment design,
PO-MOESP subspace identification, structure transform, output-error refinement, validation."""
