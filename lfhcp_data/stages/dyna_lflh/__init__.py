"""The stages of the Dyna-LfLH method (docs/method.md section 12), each replacing LfH-CP's stage of its
name when ``hallucinate.method = "dyna-lflh"`` (``stages.registry.METHOD_STAGES``): ``hallucinate``
(h_psi with the velocity head), ``filter`` (every drawn obstacle kept, the window judged) and
``sample`` (the drawn obstacles themselves, augmented as LfH-CP's). Their outputs have LfH-CP's
shapes, so ``render``, ``coverage`` and ``report`` run unchanged."""
