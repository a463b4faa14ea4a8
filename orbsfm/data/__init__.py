"""What training and evaluation read: snippets from the prepared and ORB stores."""
