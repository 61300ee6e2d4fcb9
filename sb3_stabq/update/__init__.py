"""What one training step computes and how: the algorithms' base class and its train loop (``off_policy``), the
losses and TD targets (``losses``), Adam's step on tensors (``optim``), the compiled update (``compile``) and
``asymmetry="auto"`` (``asymmetry``). Imports ``sb3_stabq.networks`` only (docs/misc/architecture.md)."""
