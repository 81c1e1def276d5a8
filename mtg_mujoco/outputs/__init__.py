"""What a run leaves behind: files (CSV, JSON, YAML, tables), figures in one style, videos."""
