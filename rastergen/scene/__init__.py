"""City context, sun and sky (stage ``scene``); see DESIGN.md."""
