"""Where a design is scored: LP, HM, their companions, ESP and separability, and the evaluator."""
