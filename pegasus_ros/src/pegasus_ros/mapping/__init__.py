"""Map building (thesis section 3.3.5): rectification and maps from geotagged images, pure logic."""
