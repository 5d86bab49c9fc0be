"""The Stackelberg game of the two partners: its loop, snapshots and commands, the timeline of its history
and the limbic-vs-central comparison."""
