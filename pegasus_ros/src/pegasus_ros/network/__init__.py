"""The emulated wireless mesh (pegasus_net_sim) and its signal/noise traces."""
