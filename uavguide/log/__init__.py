"""Flight records, the MCAP writer/reader and replay, the MAVLink .tlog writer and the Foxglove messages."""
