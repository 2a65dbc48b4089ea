"""The hallucination function h_psi and its training (docs/method.md section 4), free of run-directory logic.

Modules, in the order the data flows: ``plans`` (windows as tensors, the y-flip), ``hallucinator``
(the network and its time masks), ``losses`` (every loss term), ``schedule`` (phases, tau and the
loss weights per epoch), ``training`` (the loop, validation, resume), ``checkpoint`` (the model
file and the training checkpoint), ``reconstruct`` (phase-1 and phase-2 reconstructions), ``critical``
(critical points drawn and selected for the filter) and ``device`` (the one device policy).
"""
