"""nocode-hrc common library: message contracts, topics, the MQTT bus, configuration, the service runner."""
