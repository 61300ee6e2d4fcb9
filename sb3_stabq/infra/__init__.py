"""What a long run needs around the algorithm: the checkpoint store (``checkpoint``), resumable training
(``resume``), diagnostics callbacks (``callbacks``) and memory probes (``memory``). Imports no other room of the
package (docs/misc/architecture.md)."""
