"""The paper report: every study run and written up as Markdown with its figures, and its sections."""
