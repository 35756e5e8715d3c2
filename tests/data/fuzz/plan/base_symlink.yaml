base: link.xml
faults: {kinds: [leak]}
