// Reports (issue 6): being written.
