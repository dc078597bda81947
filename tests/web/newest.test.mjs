// Tests of web/js/newest.js: of two reads of one kind in flight, the older one's answer
// is dropped whichever order they come back in; an event supersedes a read in flight;
// kinds are independent.
import assert from 'node:assert/strict';
import { Newest } from '../../web/js/newest.js';

// Two reads of a "session" answered out of order, applied as app.js applies them.
async function outOfOrder(newest, eventBetween) {
  let shown = null;
  const read = async (value, delayMs) => {
    const current = newest.ask('session');
    await new Promise((r) => setTimeout(r, delayMs));
    if (current()) shown = value;
  };
  const first = read('old', 40);  // asked first, answered last
  if (eventBetween) newest.ask('session');
  const second = eventBetween ? Promise.resolve() : read('new', 5);
  await Promise.all([first, second]);
  return shown;
}

const n = new Newest();
assert.equal(await outOfOrder(n, false), 'new', 'the older answer, arriving last, must not win');
assert.equal(await outOfOrder(n, true), null, 'an event after the read supersedes it');
// In order, each answer is applied.
const current = n.ask('coverage');
assert.equal(current(), true);
const later = n.ask('coverage');
assert.equal(current(), false);
assert.equal(later(), true);
// Kinds do not supersede each other.
const s = n.ask('suggestions');
n.ask('session');
assert.equal(s(), true);
assert.equal(later(), true);
console.log('newest: ok');
