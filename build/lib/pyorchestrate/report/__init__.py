"""Results for people: the paper's figures, the stick-figure animation and a self-contained HTML report."""
