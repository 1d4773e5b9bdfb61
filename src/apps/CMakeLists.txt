# the millwear command
