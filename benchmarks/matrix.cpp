// Matrix cells (issue 6): being written.
