"""The terminal app (Textual): screens drive procedures in thread workers that post messages."""
