"""Views of gaits: videos, figures, exports."""
