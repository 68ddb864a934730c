"""What a person looks at: PNG figures (matplotlib) and the Rerun recording."""
