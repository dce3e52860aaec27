"""The NLP of one step and its solver object: the transcription every method
shares (problem: phases, dynamics, guards, limits, apex conditions), the
passive seed (seed), IPOPT plumbing with its bounded cache and deadlines
(ipopt), and reading a Plan out of a solution (readout)."""
