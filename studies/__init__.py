"""One-off studies behind the numbers in docs/ (not shipped, outside the test suites): run as
``python studies/<name>.py``; each module says which page its numbers feed."""
