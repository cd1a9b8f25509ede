#!/usr/bin/env python3
from pegasus_ros.nodes.image_clients_node import main

main()
