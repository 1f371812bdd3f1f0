"""The macro-level scheduler: candidates, allocation, sequencing and the shift simulation (report section 2.1.3)."""
