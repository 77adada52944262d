"""Pages to look at: a walked step in 3-D (:mod:`.step_page`) written as self-contained HTML (:mod:`.html`)."""
