"""The Dyna-LfLH baseline's h_psi (docs/method.md section 12): ``network`` (the velocity head and the
rollout), ``losses``, ``training`` (LfH-CP's loop with moving obstacles), ``trained`` (the model file)
and ``acceptance`` (draws judged for the filter)."""
