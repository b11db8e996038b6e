"""Flight records, the MCAP writer/reader and replay."""
