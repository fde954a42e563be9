// @ts-check
// Which dive a dive picker shows (the Model tab's, the dive log's selection): the newest offered,
// unless the user chose another one. Polled lists grow while a page is open (the dive of the
// manoeuvre just flown appears when the vehicle is disarmed): a picker that kept whatever it
// showed first would identify the previous dive; one that always jumped to the newest would
// take the user's choice away. Choosing the newest is choosing to follow the newest.

/**
 * The id to show: `chosen` while it is still offered, else the first (newest) offered, else null.
 * @param {{id: string}[]} offered newest first
 * @param {string | null} chosen the user's explicit choice, or null
 * @returns {string | null}
 */
export function chooseDive(offered, chosen) {
  if (chosen !== null && offered.some((d) => d.id === chosen)) return chosen;
  return offered.length ? offered[0].id : null;
}

/**
 * What picking `picked` means: null (follow the newest) when it is the newest offered, else it.
 * @param {{id: string}[]} offered newest first
 * @param {string} picked
 * @returns {string | null}
 */
export function choiceOf(offered, picked) {
  return offered.length && offered[0].id === picked ? null : picked;
}
