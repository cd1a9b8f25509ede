#!/usr/bin/env python3
from pegasus_ros.nodes.live_map_node import main

main()
