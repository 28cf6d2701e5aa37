"""validation — reference scenes comparing smolagg with dnsdem and with the seed paper; reports
give error against run time."""
